"""What the command line shows a user: progress bars, campaign messages, the final summary, where
``rackfem plot`` writes. No simulation runs here (a few seconds in all)."""

from __future__ import annotations

import logging
import subprocess
import sys
import warnings
from pathlib import Path

import numpy as np
import pytest

from rackfem.campaigns.executor import RunOutcome, RunSpec, SimulatedTimeBar, run_campaign
from rackfem.cli.run import plot_dir
from rackfem.cli.study import summary_lines


def test_simulated_time_bar_stays_in_range_and_ends_full(capsys) -> None:
    """Times a rounding below 0 and past the end are clamped (no TqdmWarning, no negative
    percentage); the total follows a growing t_end; a finished run ends at 100 %."""
    bar = SimulatedTimeBar(desc="20 km/h")
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # a TqdmWarning ("clamping frac") would raise here
        bar(-1e-17, 1.3)
        assert bar._bar.n == 0.0
        bar(0.5, 1.3)
        bar(0.7, 1.4)  # stage 1 took longer: the total grows
        assert bar._bar.total == 1.4
        bar(2.0, 1.4)
        assert bar._bar.n == 1.4
        bar(1.38, 1.4)  # the last report comes before the end
        bar.close()
    err = capsys.readouterr().err
    assert "-0%" not in err and "-0.0" not in err
    assert "100%" in err.splitlines()[-1] or "100%" in err.rsplit("\r", 1)[-1]


def test_exudyn_import_prints_nothing() -> None:
    """Importing rackfem and then exudyn (fast build) writes nothing to stdout or stderr."""
    code = "import rackfem, exudyn; import rackfem.simulation.run"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120,
                         cwd=str(Path(__file__).resolve().parents[2]))
    assert out.returncode == 0, out.stderr
    assert out.stdout == "" and out.stderr == "", (out.stdout, out.stderr)


def test_reused_runs_are_announced(tmp_path: Path, capsys) -> None:
    """A campaign whose runs are all finished says so in one line and starts nothing."""
    import h5py

    specs = [RunSpec("name = 'x'\n", v, 0.1, "train") for v in (15.0, 20.0)]
    for s in specs:
        with h5py.File(tmp_path / s.file_name(), "w") as h5:
            h5.create_group("signals").create_dataset("time", data=np.zeros(3))

    class NoExecutor:
        def submit(self, *a, **k):  # pragma: no cover - must not be called
            raise AssertionError("a cached run was resubmitted")

    out = run_campaign(specs, tmp_path, progress=True, executor=NoExecutor())
    assert [o.status for o in out] == ["cached", "cached"]
    assert f"2 of 2 runs reused from {tmp_path}" in capsys.readouterr().err


def test_reused_runs_are_logged_when_verbose(tmp_path: Path, caplog) -> None:
    """With logging at INFO (``rackfem -v``) the same message goes to the log instead."""
    import h5py

    spec = RunSpec("name = 'y'\n", 15.0, 0.1)
    with h5py.File(tmp_path / spec.file_name(), "w") as h5:
        h5.create_group("signals").create_dataset("time", data=np.zeros(3))
    with caplog.at_level(logging.INFO, logger="rackfem.campaigns.executor"):
        run_campaign([spec], tmp_path, progress=True)
    assert any("1 of 1 runs reused" in r.getMessage() for r in caplog.records)


def test_summary_lines_of_a_full_and_an_empty_summary(tmp_path: Path) -> None:
    """The final lines name the path shares, the synthesis error, the comfort validity, the wall
    time and the figures; a summary without those keys gives the lines it can, no error."""
    (tmp_path / "fig10_target_20kmh.png").write_bytes(b"")
    summary = {
        "runs": [{"status": "cached"}, {"status": "done"}],
        "validation": {"20kmh": {
            "otpa_path_shares_percent": [49.7, 0.3, 49.7, 0.3], "true_path_shares_percent": [35.8, 14.2, 35.8, 14.2],
            "overall_level_error_db": -0.58, "third_octave_band_error_db_max_abs_20_500hz": 6.04,
            "comfort": {"record_length_s": 2.0, "below_noise_floor": ["iso2631.a_wy_m_s2"],
                        "validity": {"en12299_n_mv": {"valid": False, "required_s": 300.0, "reason": "r"},
                                     "sperling": {"valid": True, "required_s": 2.0, "reason": "ok"}}}}},
    }
    text = "\n".join(summary_lines(summary, tmp_path, 12.3))
    assert "OTPA 49.7 / 0.3 / 49.7 / 0.3 %" in text and "true 35.8 / 14.2 / 35.8 / 14.2 %" in text
    assert "-0.58 dB" in text and "6.0 dB" in text
    assert "EN 12299 N_MV (needs 300 s)" in text and "2.0 s record" in text and "Sperling" not in text
    assert "below the numerical noise floor (round-off, not vibration): a_wy" in text
    assert "2 runs (1 computed, 1 reused) in 12 s wall" in text
    assert "1 figures" in text and str(tmp_path) in text
    bare = summary_lines({}, tmp_path)
    assert len(bare) == 1 and "summary.json" in bare[0]
    odd = summary_lines({"validation": {"20kmh": {"comfort": {"validity": {"x": "not a dict"}}}}}, tmp_path)
    assert odd[0].startswith("20kmh")


def test_flagged_chatter_runs_in_the_study_summary_and_the_sweep_table(tmp_path: Path, caplog) -> None:
    """A run flagged by the numerical chatter check is a line of the study's summary, an entry of its
    ``numerical_chatter`` block (and a warning) and a ``flagged ...`` cell of the sweep table; a run without
    the check (an older file) is counted, not flagged."""
    import json
    from types import SimpleNamespace

    from rackfem.campaigns.otpa_study import chatter_block
    from rackfem.campaigns.sweep import chatter_status
    from rackfem.results.file import Result

    flagged = {"available": True, "passed": False, "threshold": 0.02, "band_low_hz": 1500.0, "band_high_hz": 5000.0,
               "max_ratio": 0.6, "max_signal": "wheel_2_normal_force", "max_time_s": 8.15,
               "first_signal": "wheel_3_normal_force", "first_time_s": 5.55}
    passed = {**flagged, "passed": True, "max_ratio": 0.001, "first_signal": None, "first_time_s": None}
    results = [Result(signals={}, attrs={"numerical_chatter_json": json.dumps(flagged)}),
               Result(signals={}, attrs={"numerical_chatter_json": json.dumps(passed)}), Result(signals={}, attrs={})]
    outcomes = [SimpleNamespace(spec=SimpleNamespace(speed_kmh=v, label="train"), path=tmp_path / f"r{v:g}.h5")
                for v in (30.0, 20.0, 15.0)]
    with caplog.at_level("WARNING"):
        block = chatter_block(outcomes, results)
    assert block["passed_runs"] == 1 and block["unchecked_runs"] == 1 and len(block["flagged_runs"]) == 1
    assert block["flagged_runs"][0]["first_signal"] == "wheel_3_normal_force"
    assert any("NUMERICAL CHATTER" in r.getMessage() and "5e-5" in r.getMessage() for r in caplog.records)
    text = "\n".join(summary_lines({"numerical_chatter": block}, tmp_path))
    assert "NUMERICAL CHATTER in the train run at 30 km/h: wheel_3_normal_force above the limit from t = 5.55 s" in text
    assert [chatter_status(r) for r in results] == ["flagged from 5.55 s (wheel_3_normal_force)", "passed", "not checked"]


@pytest.mark.parametrize("out, expected", [(None, "/data/run/r20_plots"), ("figs", "figs")])
def test_plot_writes_beside_the_result_file(out, expected) -> None:
    """``rackfem plot /data/run/r20.h5`` writes into /data/run/r20_plots/, not the current folder."""
    assert plot_dir(Path("/data/run/r20.h5"), out) == Path(expected)


def test_duration_help_describes_no_speed_ramp() -> None:
    """The --duration help of ``rackfem run`` matches the model: no speed ramp, time after the run-in."""
    from rackfem.cli.main import build_parser

    parser = build_parser()
    sub = next(a for a in parser._actions if a.dest == "command")
    helps = {a.dest: a.help for a in sub.choices["run"]._actions}
    assert "no speed ramp" in helps["duration"] and "run-in" in helps["duration"]
    assert "after the speed ramp" not in helps["duration"]


def test_run_outcome_is_unchanged() -> None:
    """RunOutcome keeps its fields (other commands read them)."""
    o = RunOutcome(RunSpec("", 1.0, 1.0), Path("x"), "done")
    assert (o.status, o.error, o.wall_s) == ("done", "", 0.0)


def test_plot_labels_and_engineering_units(tmp_path: Path) -> None:
    """Signals are named in words with their numbering and drawn in kN / mm/s^2; plot_result writes
    both figures for a synthetic result."""
    from rackfem.figures.result import engineering, plot_result, signal_label
    from rackfem.results.file import Result

    assert signal_label("wheel_3_normal_force") == "wheel 3 normal force (wheelset 2, left)"
    assert signal_label("secondary_4_acc_z") == "secondary suspension 4 vertical acceleration (other bogie, right)"
    assert signal_label("carbody_acc_z") == "car body vertical acceleration"
    v, unit = engineering(np.array([1.0e5, 2.0e5]), "N")
    assert unit == "kN" and v.tolist() == [100.0, 200.0]
    v, unit = engineering(np.array([0.004, -0.002]), "m/s^2")
    assert unit == "mm/s$^2$" and v[0] == pytest.approx(4.0)
    assert engineering(np.array([3.0]), "m/s^2")[1] == "m/s$^2$"
    t = np.arange(2000) / 5000.0
    sig = {"time": t, "pinion_mesh_force": 5e4 + 1e4 * np.sin(2 * np.pi * 55.6 * t),
           "carbody_acc_z": 1e-3 * np.sin(2 * np.pi * 55.6 * t)}
    r = Result(signals=sig, units={"time": "s", "pinion_mesh_force": "N", "carbody_acc_z": "m/s^2"},
               attrs={"speed_kmh": 20.0, "run_in_s": 0.1, "sample_rate_hz": 5000.0})
    paths = plot_result(r, tmp_path)
    assert [p.name for p in paths] == ["time_histories.png", "spectra.png"]
    assert all(p.stat().st_size > 10_000 for p in paths)
