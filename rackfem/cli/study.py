"""``rackfem study`` and ``rackfem otpa``."""

from __future__ import annotations

from pathlib import Path


def cmd_study(args) -> int:
    import time

    from rackfem.cli.main import _scenario
    from rackfem.campaigns.otpa_study import run_study, study_variants
    from rackfem.campaigns.validation import validate_buildable

    scenario = _scenario(args.scenario)
    validate_buildable(scenario, args.duration)  # what a run or the analysis would reject, before any run
    variants = study_variants(scenario)
    for label, variant in variants:
        out = Path(args.out) / label if label else Path(args.out)
        if label:
            print(f"study {label}")
        t0 = time.perf_counter()
        summary = run_study(variant, out, workers=args.workers, scheduler=args.scheduler, duration_s=args.duration)
        print("\n".join(summary_lines(summary, out, time.perf_counter() - t0)))
    return 0


def _numbers(values, fmt: str = "{:.1f}") -> str:
    try:
        return " / ".join(fmt.format(float(v)) for v in values)
    except (TypeError, ValueError):
        return "?"


#: Names of the comfort and safety entries in the printed summary (summary.json keeps the keys).
_INDEX_NAMES = {"iso2631": "ISO 2631 a_w", "sperling": "Sperling", "en12299_n_mv": "EN 12299 N_MV",
                "en12299_cc": "EN 12299 Cc", "y_over_q": "Y/Q", "dq_over_q": "dQ/Q",
                "iso2631.a_wx_m_s2": "a_wx", "iso2631.a_wy_m_s2": "a_wy", "iso2631.a_wz_m_s2": "a_wz",
                "iso2631.a_v_m_s2": "a_v", "iso2631.a_wz_wb_m_s2": "a_wz (Wb)", "sperling.lateral": "Sperling lateral",
                "sperling.vertical": "Sperling vertical", "en12299.n_mv": "N_MV",
                **{f"en12299.a_{a}p95_m_s2": f"EN 12299 a_{a}P95" for a in "xyz"},
                **{f"en12299.cc_{a}_max_m_s2": f"EN 12299 Cc_{a}" for a in "xyz"}}


def _validity_notes(comfort: dict) -> list[str]:
    """Short notes on the comfort and safety indices that are not valid for the record, or below the noise floor."""
    notes = []
    invalid = [(name, v) for name, v in (comfort.get("validity") or {}).items() if isinstance(v, dict) and not v.get("valid", True)]
    if invalid:
        length = comfort.get("record_length_s")
        rec = f"{length:.1f} s record" if isinstance(length, (int, float)) else "record"
        parts = [f"{_INDEX_NAMES.get(name, name)} (needs {v['required_s']:.3g} s)"
                 if isinstance(v.get("required_s"), (int, float)) else _INDEX_NAMES.get(name, name) for name, v in invalid]
        notes.append(f"not valid for the {rec}: {', '.join(parts)}")
    below = comfort.get("below_noise_floor") or []
    if below:
        notes.append(f"below the numerical noise floor (round-off, not vibration): {', '.join(_INDEX_NAMES.get(b, b) for b in below)}")
    return notes


def summary_lines(summary: dict, out: Path, wall_s: float | None = None) -> list[str]:
    """The few lines ``rackfem study`` ends with: path shares, synthesis errors, comfort validity, runs
    flagged by the numerical chatter check, wall time, where the figures are. Missing keys are left out, never an error."""
    lines = []
    for tag, v in (summary.get("validation") or {}).items():
        line = f"{tag}: path shares OTPA {_numbers(v.get('otpa_path_shares_percent', []))} %"
        if "true_path_shares_percent" in v:
            line += f", true {_numbers(v['true_path_shares_percent'])} %"
        if isinstance(v.get("overall_level_error_db"), (int, float)):
            line += f"; synthesis error {v['overall_level_error_db']:+.2f} dB overall"
        if isinstance(v.get("third_octave_band_error_db_max_abs_20_500hz"), (int, float)):
            line += f", {v['third_octave_band_error_db_max_abs_20_500hz']:.1f} dB max in 1/3 octaves"
        lines.append(line)
        lines.extend(f"  comfort: {n}" for n in _validity_notes(v.get("comfort") or {}))
    chatter = summary.get("numerical_chatter") or {}
    for f in chatter.get("flagged_runs") or []:
        lines.append(f"NUMERICAL CHATTER in the {f['role']} run at {f['speed_kmh']:g} km/h: {f['first_signal']} above the limit "
                     f"from t = {f['first_time_s']:.2f} s (max {f['max_ratio']:.3f} of the static wheel load, limit "
                     f"{f['threshold']:g}); its forces and safety indices are not valid (try solver.time_step_s = 5e-5)")
    runs = summary.get("runs") or []
    if runs:
        reused = sum(r.get("status") == "cached" for r in runs)
        lines.append(f"{len(runs)} runs ({len(runs) - reused} computed, {reused} reused)"
                     + (f" in {wall_s:.0f} s wall" if wall_s is not None else ""))
    elif wall_s is not None:
        lines.append(f"wall time {wall_s:.0f} s")
    n_png = len(list(out.glob("*.png")))
    lines.append(f"wrote {out / 'summary.json'} and {n_png} figures in {out}/ (see docs/figures.md)")
    return lines


def cmd_otpa(args) -> int:
    from rackfem.cli.main import _scenario
    from rackfem.results.file import Result
    from rackfem.campaigns.otpa_study import analyse

    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    scenario = _scenario(args.scenario)
    summary = analyse([Result.load(p) for p in args.train], [Result.load(p) for p in args.validate], scenario, out)
    from rackfem._io import atomic_write_json

    atomic_write_json(out / "summary.json", summary)
    print("\n".join(summary_lines(summary, out)))
    return 0


def register(sub) -> None:
    """Add the subcommands to the CLI."""
    from rackfem.cli.main import add_campaign_arguments

    p = sub.add_parser("study", help="OTPA campaign: training and validation speeds, OTPA, figures, summary.json")
    p.add_argument("scenario", nargs="?", help="scenario TOML file (default: bundled Ziyang scenario)")
    p.add_argument("--out", default="rackfem-out", help="output directory (default: rackfem-out)")
    add_campaign_arguments(p)
    p.set_defaults(func=cmd_study)

    p = sub.add_parser("otpa", help="OTPA on existing result files")
    p.add_argument("--train", nargs="+", required=True, help="training result files")
    p.add_argument("--validate", nargs="+", required=True, help="validation result files")
    p.add_argument("--out", required=True, help="output directory")
    p.add_argument("--scenario", default=None, help="scenario for the OTPA settings (default: bundled)")
    p.set_defaults(func=cmd_otpa)
