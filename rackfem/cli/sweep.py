"""``rackfem sweep``: every run of a scenario's ``[sweep]``, a table of key scalars."""

from __future__ import annotations

import math
from pathlib import Path


def cmd_sweep(args) -> int:
    from rackfem.cli.main import _scenario
    from rackfem.campaigns.sweep import SCALAR_UNITS, run_sweep
    from rackfem.campaigns.validation import check_sweep_fits

    scenario = _scenario(args.scenario)
    check_sweep_fits(scenario, args.duration)
    rows = run_sweep(scenario, args.out, workers=args.workers, scheduler=args.scheduler, duration_s=args.duration,
                     progress=not args.no_progress)
    fixed = {"speed_kmh", "status", "file", "error", "numerical_chatter", *SCALAR_UNITS}
    axes = [k for k in rows[0] if k not in fixed] if rows else []
    short = {"wheel_load_mean_n": "wheel mean N", "wheel_load_rms_dynamic_n": "wheel rms N", "mesh_force_mean_n": "mesh mean N",
             "mesh_force_rms_dynamic_n": "mesh rms N", "mesh_force_peak_frequency_hz": "mesh peak Hz",
             "carbody_acc_z_level_db": "car-body dB"}
    cols = ["speed_kmh", *axes, "status", *SCALAR_UNITS]
    names = [short.get(c, c) for c in cols]
    width = [max(len(n), 10) for n in names]
    print("  ".join(f"{n:>{w}s}" for n, w in zip(names, width)))
    for row in rows:
        print("  ".join(_cell(row.get(c, ""), w) for c, w in zip(cols, width)))
    counts = {s: sum(r["status"] == s for r in rows) for s in ("cached", "done", "failed")}
    print(f"{len(rows)} run(s): {counts['cached']} cached, {counts['done']} done, {counts['failed']} failed; "
          f"wrote {Path(args.out) / 'sweep.csv'} and sweep.json")
    for r in rows:
        if str(r.get("numerical_chatter", "")).startswith("flagged"):
            print(f"  NUMERICAL CHATTER at {r['speed_kmh']:g} km/h ({r['file']}): {r['numerical_chatter']}; its forces are not "
                  f"valid from there on (try solver.time_step_s = 5e-5)")
    failed = [r for r in rows if r["status"] == "failed"]
    for r in failed:
        print(f"  failed at {r['speed_kmh']:g} km/h: {r['error']}")
    return 1 if failed else 0


def _cell(value, width: int) -> str:
    if isinstance(value, float):
        return f"{'-':>{width}s}" if math.isnan(value) else f"{value:>{width}.6g}"
    return f"{value!s:>{width}s}"


def register(sub) -> None:
    """Add the subcommand to the CLI."""
    from rackfem.cli.main import add_campaign_arguments

    p = sub.add_parser("sweep", help="run the [sweep] of a scenario; writes a table of key scalars per run")
    p.add_argument("scenario", nargs="?", help="scenario TOML file with a [sweep] section (default: bundled)")
    p.add_argument("--out", default="rackfem-sweep", help="output directory (runs/, sweep.csv, sweep.json)")
    add_campaign_arguments(p)
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.set_defaults(func=cmd_sweep)
