"""``rackfem bench``: the benchmarks of :mod:`rackfem.campaigns.bench`, printed for the user."""

from __future__ import annotations

import os

import exudyn as exu

from rackfem.campaigns.bench import (LINEARISED_BENCH_STEP_S, bench_plain_newmark, bench_track, bench_train,
                                     contact_predictors, coupling_schemes, fixed_cost, format_fixed_cost, marginal_cost)


def report(duration_s: float = 0.5, whole_runs: bool = True, fixed_only: bool = False) -> int:
    """Print every benchmark of ``rackfem bench``; ``fixed_only``: only the fixed cost of a run
    (process start to the first step of stage 2, warm caches) of the rigid and the full flexible default."""
    if fixed_only:
        print(f"fixed cost of a run at 30 km/h (process start to the first step of stage 2, after a warm-up process); "
              f"load average {os.getloadavg()[0]:.2f} at the start")
        for label, ws, pin in (("rigid", "rigid", "rigid"), ("4 flexible wheelsets + flexible pinion", "flexible", "flexible")):
            print(format_fixed_cost(label, fixed_cost(ws, pin)), flush=True)
        return 0

    print(f"rackfem benchmarks, h = 1e-4 s, {duration_s} s simulated per case (Exudyn {exu.__version__}); "
          f"load average {os.getloadavg()[0]:.2f} at the start")
    free = None
    for name, kw in (("track alone, free", {}), ("track alone, moving load (8 wheels + pinion)", {"moving_load": True})):
        r = bench_track(duration_s, **kw)
        free = free or r
        print(f"  {name:46s} {r['seconds_per_simulated_second']:6.2f} s/s  ({r['n_coordinates']} coordinates, "
              f"Newton it/step {r['newton_iterations'] / r['steps']:.2f})")
    pn = bench_plain_newmark(duration_s)
    print(f"  {'track alone, plain pre-factorised Newmark step':46s} {pn['seconds_per_simulated_second']:6.2f} s/s  "
          f"(banded Cholesky, bandwidth {pn['bandwidth']}; Exudyn free track / plain = "
          f"{free['seconds_per_simulated_second'] / pn['seconds_per_simulated_second']:.2f})")
    r = bench_train(duration_s)
    print(f"  {'rigid train on the default track, 30 km/h':46s} {r['seconds_per_simulated_second']:6.2f} s/s  ({r['n_ode2']} ODE2 "
          f"coordinates: {r['n_track_coordinates']} track + {r['n_vehicle_bodies']} rigid bodies; Newton it/step "
          f"{r['newton_iterations_per_step']:.2f}; Python coupling {r['coupling_us_per_step']:.0f} us/step; "
          f"build {r['build_s']:.1f} s)")
    rf = bench_train(duration_s, wheelsets="flexible")
    print(f"  {'4 flexible (modal) wheelsets, 30 km/h':46s} {rf['seconds_per_simulated_second']:6.2f} s/s  "
          f"({rf['n_modal_coordinates']} modal coordinates; {rf['seconds_per_simulated_second'] / r['seconds_per_simulated_second']:.2f}"
          f" x rigid; Python coupling {rf['coupling_us_per_step']:.0f} us/step)")
    rp = bench_train(duration_s, wheelsets="flexible", pinion="flexible")
    print(f"  {'4 flexible wheelsets + flexible pinion, 30 km/h':46s} {rp['seconds_per_simulated_second']:6.2f} s/s  "
          f"({rp['n_modal_coordinates']} modal coordinates, {rp['n_pinion_modes']} of the pinion; "
          f"{rp['seconds_per_simulated_second'] / r['seconds_per_simulated_second']:.2f}"
          f" x rigid; Python coupling {rp['coupling_us_per_step']:.0f} us/step)")
    if not whole_runs:
        return 0
    print("whole runs at 30 km/h: marginal wall per simulated second ((2 s run - 1 s run) / 1 s, after a warm-up), "
          "fixed cost (process start to the first step of stage 2, after a warm-up process)")
    variants = [(scheme, predictor) for scheme in coupling_schemes()
                for predictor in (contact_predictors() if scheme == "staggered" else ("half_step",))]
    for scheme, predictor in variants:
        models = [("rigid", "rigid", "rigid"), ("4 flexible wheelsets + flexible pinion", "flexible", "flexible")]
        solver = {"coupling": scheme}
        if scheme == "staggered":
            solver["contact_predictor"] = predictor
        if scheme == "linearised":  # rigid bodies only; run at the step it is meant for
            models = models[:1]
            solver["time_step_s"] = LINEARISED_BENCH_STEP_S
        for label, ws, pin in models:
            extra = {"solver": solver}
            if scheme == "linearised":  # the configuration it models (rackfem.simulation.implicit.check_supported)
                extra.update(vehicle={"pinion_mount": "bogie"}, track={"rack_longitudinal_model": "rigid"})
            mc = marginal_cost(ws, pin, extra=extra)
            fc = fixed_cost(ws, pin, extra=extra)
            print(f"  {scheme + ('' if predictor == 'half_step' else ' ' + predictor):16s} {label:40s} marginal {mc['marginal_s_per_s']:6.2f} s/s wall, "
                  f"{mc['marginal_cpu_s_per_s']:6.2f} s/s CPU; fixed {fc['fixed_s']:5.2f} s ({fc['fixed_cpu_s']:.2f} s CPU; "
                  f"start-up {fc['startup_s']:.2f} s, build {fc['build_s']:.2f} s, stage 1 {fc['stage1_s']:.2f} s) "
                  f"(h = {mc['time_step_s']:g} s, walls {mc['wall_short_s']:.1f} / {mc['wall_long_s']:.1f} s, "
                  f"run-in {mc['run_in_s'][0]:.2f} / {mc['run_in_s'][1]:.2f} s, stage 1 {fc['stage1_method']}; "
                  f"load {os.getloadavg()[0]:.2f})")
    return 0


def cmd_bench(args) -> int:
    return report(args.duration, whole_runs=not args.quick, fixed_only=args.fixed_cost)


def register(sub) -> None:
    """Add the subcommand to the CLI."""
    from rackfem.cli.main import positive_float

    p = sub.add_parser("bench", help="wall seconds per simulated second of the reference models, with model sizes")
    p.add_argument("--duration", type=positive_float, default=0.5, help="simulated seconds per case (default 0.5)")
    p.add_argument("--quick", action="store_true",
                   help="only the running-stage cases (skip the marginal and fixed costs of whole runs, several minutes)")
    p.add_argument("--fixed-cost", action="store_true",
                   help="only the fixed cost of a run (process start to the first step of stage 2, warm caches; split into "
                        "start-up, build, stage 1), rigid and full flexible")
    p.set_defaults(func=cmd_bench)
