"""``rackfem run`` and ``rackfem plot``."""

from __future__ import annotations

from pathlib import Path

from rackfem.errors import RackfemUserError


def cmd_run(args) -> int:
    from rackfem.campaigns.executor import SimulatedTimeBar
    from rackfem.cli.main import _scenario
    from rackfem.simulation.run import run_two_stage
    from rackfem.simulation.stability import chatter_summary, result_chatter

    scenario = _scenario(args.scenario)
    out = Path(args.out)
    if out.suffix not in (".h5", ".hdf5"):
        raise RackfemUserError(f"--out: expected a .h5 file name, got '{out}'")
    bar = SimulatedTimeBar(disable=args.quiet)
    finished = False
    try:
        result = run_two_stage(scenario, args.speed / 3.6, args.duration, progress=bar)
        finished = True
    finally:
        bar.close(finished=finished)
    result.save(out)
    print(f"wrote {out} (stage 1 residual {result.attrs['stage1_load_balance_residual']:.1e}, "
          f"wall {result.attrs['wall_time_s']:.1f} s for {result.attrs['simulated_time_s']:.2f} s simulated)")
    print(rack_safety_line(result.attrs.get("rack_safety_json")))
    print(chatter_summary(result_chatter(result.attrs)))
    return 0


def rack_safety_line(indices_json: str | None) -> str:
    """One line with the run's rack safety indices (result attribute ``rack_safety_json``)."""
    import json

    if not indices_json:
        return "rack safety: not computed"
    d = json.loads(indices_json)
    if d.get("available") is False:
        return f"rack safety: not computed ({d.get('reason', '')})"

    def num(v, fmt):
        return "n/a" if v is None else format(v, fmt)

    c, e, tf, dq, yq = d["climb_out"], d["engagement"], d["tooth_force"], d["dq_over_q"], d["y_over_q"]
    depth = (f"engagement depth min {e['depth_min_m'] * 1e3:.2f} mm (limit {e['limit_m'] * 1e3:.2f})"
             if e.get("available") else "engagement depth n/a")
    return (f"rack safety: climb-out S_min {num(c['safety_min'], '.2f')} (limit {c['limit']:g}), {depth}, "
            f"tooth force max {tf['max_n'] / 1e3:.1f} kN = {tf['utilisation']:.2f} of rated, "
            f"Y/Q max {num(yq['max_abs'], '.2f')}, dQ/Q max {dq['max']:.2f} about the mean, "
            f"{num(dq.get('max_against_static'), '.2f')} against the static load")


def plot_dir(result_file: Path, out: str | None) -> Path:
    """Where ``rackfem plot`` writes: ``--out`` if given, else ``<file stem>_plots/`` beside the result file."""
    return Path(out) if out else result_file.parent / f"{result_file.stem}_plots"


def cmd_plot(args) -> int:
    from rackfem.figures.result import plot_result
    from rackfem.results.file import Result

    src = Path(args.result)
    result = Result.load(src)
    paths = plot_result(result, plot_dir(src, args.out), signals=args.signals)
    for p in paths:
        print(f"wrote {p}")
    return 0


def register(sub) -> None:
    """Add the subcommands to the CLI."""
    from rackfem.cli.main import positive_float

    p = sub.add_parser("run", help="two-stage simulation at one speed; writes one HDF5 result file")
    p.add_argument("scenario", nargs="?", help="scenario TOML file (default: bundled Ziyang scenario)")
    p.add_argument("--speed", type=positive_float, required=True, help="train speed in km/h")
    p.add_argument("--duration", type=positive_float, default=None, help="recorded time after the run-in (solver.run_in_s), s; the train starts at full speed, "
                        "there is no speed ramp (default: study.duration_s)")
    p.add_argument("--out", required=True, help="result file (.h5)")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(func=cmd_run)

    p = sub.add_parser("plot", help="time histories and spectra of a result file (PNG)")
    p.add_argument("result", help="result file (.h5)")
    p.add_argument("--out", default=None, help="output directory (default: <result file stem>_plots/ beside the file)")
    p.add_argument("--signals", nargs="*", default=None, help="signal names (default: a standard set)")
    p.set_defaults(func=cmd_plot)
