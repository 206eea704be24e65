"""Campaigns: sweep expansion, failure records, resuming a killed sweep, a real Dask cluster, regression runs.

The simulation tests use tiny runs (0.3 s equilibrium, 0.05 s run-in, 0.1 s recorded: about 5 s
of wall each); the kill-and-resume test and the Dask test run the CLI. Nothing here is slow (about 90 s in all)
but the regression cases of the scenario files (SCENARIO_CASES, 20-40 s of wall each on the loaded 2-core
machine): they run in the slow tier, one test each.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from rackfem.campaigns.executor import RunSpec, run_campaign
from rackfem.errors import ScenarioError
from rackfem.results.file import Result
from rackfem.scenario import apply_overrides, default_scenario, load_scenario, scenario_from_toml_text, scenario_to_toml
from rackfem.campaigns.sweep import expand_sweep, key_scalars, peak_frequency, sweep_points

TINY = """\
name = "tiny sweep"

[solver]
equilibrium_duration_s = 0.3
run_in_s = 0.05

[sweep]
speeds_kmh = "{speeds}"
"""


def tiny_toml(tmp_path: Path, speeds: str = "20, 25, 30") -> Path:
    path = tmp_path / "tiny.toml"
    path.write_text(TINY.format(speeds=speeds))
    return path


def _default_sigint() -> None:
    # A shell without job control starts background jobs with SIGINT ignored, and Python keeps an
    # ignored SIGINT ignored; give the CLI the disposition an interactive Ctrl-C would meet.
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def rackfem_cli(*args: str, **kwargs) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, "-m", "rackfem", *args], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True, preexec_fn=_default_sigint, **kwargs)


# --- sweep expansion (no simulation) ---------------------------------------------------------


def test_sweep_is_the_cartesian_product_with_distinct_keys():
    s = apply_overrides(default_scenario(), {"sweep": {"speeds_kmh": "20, 30", "gradient_permille": "60, 120, 200",
                                                       "carbody_mass_kg": "32000, 40000"}}, "test")
    points = sweep_points(s, duration_s=0.5)
    assert len(points) == 2 * 3 * 2
    assert len({p.spec.key for p in points}) == len(points)
    seen = set()
    for p in points:
        run = scenario_from_toml_text(p.spec.scenario_toml)
        assert run.track.gradient_permille == p.overrides["track.gradient_permille"]
        assert run.vehicle.carbody_mass_kg == p.overrides["vehicle.carbody_mass_kg"]
        assert run.sweep == type(run.sweep)()  # the sweep section does not enter a run
        assert p.spec.duration_s == 0.5
        seen.add((p.speed_kmh, run.track.gradient_permille, run.vehicle.carbody_mass_kg))
    assert len(seen) == 12


def test_rack_pitch_error_is_a_sweep_axis():
    """The rack pitch error sweeps like the other axes and is range-checked (<= 10 mm)."""
    s = apply_overrides(default_scenario(), {"sweep": {"speeds_kmh": "20",
                                                       "rack_pitch_error_std_m": "0, 2e-4, 5e-4"}}, "t")
    points = sweep_points(s, duration_s=0.5)
    got = [scenario_from_toml_text(p.spec.scenario_toml).irregularity.rack_pitch_error_std_m
           for p in points]
    assert got == [0.0, 2e-4, 5e-4] and len({p.spec.key for p in points}) == 3
    bad = apply_overrides(default_scenario(), {"sweep": {"rack_pitch_error_std_m": "0.02"}}, "t")
    with pytest.raises(ScenarioError, match="irregularity.rack_pitch_error_std_m"):
        expand_sweep(bad)


def test_extending_a_sweep_keeps_the_keys_of_its_runs():
    """Adding a speed or a gradient reuses every finished run (same content hash)."""
    a = apply_overrides(default_scenario(), {"sweep": {"speeds_kmh": "20", "gradient_permille": "60"}}, "t")
    b = apply_overrides(default_scenario(), {"sweep": {"speeds_kmh": "20, 30", "gradient_permille": "60, 90"}}, "t")
    assert {s.key for s in expand_sweep(a)} <= {s.key for s in expand_sweep(b)}


def test_unswept_scenario_runs_the_speeds_only():
    specs = expand_sweep(default_scenario())
    assert [s.speed_kmh for s in specs] == [20.0, 30.0]
    assert specs[0].duration_s == default_scenario().study.duration_s


def test_sweep_values_are_checked(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text('[sweep]\ngradient_permille = "60, 900"\n')
    with pytest.raises(ScenarioError, match="track.gradient_permille"):
        expand_sweep(load_scenario(bad))
    bad.write_text('[sweep]\ncarbody_mass_kg = "32000, heavy"\n')
    with pytest.raises(ScenarioError, match="sweep.carbody_mass_kg"):
        load_scenario(bad)
    bad.write_text('[sweep]\nmesh_level = "coarse, fin"\n')
    with pytest.raises(ScenarioError, match="sweep.mesh_level"):
        load_scenario(bad)
    out = subprocess.run([sys.executable, "-m", "rackfem", "sweep", str(bad), "--out", str(tmp_path / "o")],
                         capture_output=True, text=True)
    assert out.returncode == 2 and "sweep.mesh_level" in out.stderr and "Traceback" not in out.stderr


def test_key_scalars_of_a_synthetic_result():
    fs, f0 = 5000.0, 55.6
    t = np.arange(0, 0.4, 1 / fs)
    signals = {"time": t, "pinion_mesh_force": 5e4 + 2e3 * np.sin(2 * np.pi * f0 * t), "carbody_acc_z": 0.01 * np.sin(2 * np.pi * 30 * t)}
    for k in range(1, 9):
        signals[f"wheel_{k}_normal_force"] = 5e4 + 100.0 * k + 300.0 * np.sin(2 * np.pi * 40 * t + k)
    r = Result(signals, attrs={"sample_rate_hz": fs, "run_in_s": 0.1})
    s = key_scalars(r)
    assert s["mesh_force_mean_n"] == pytest.approx(5e4, rel=1e-3)
    assert s["mesh_force_rms_dynamic_n"] == pytest.approx(2e3 / np.sqrt(2), rel=1e-2)
    assert s["mesh_force_peak_frequency_hz"] == pytest.approx(f0, abs=0.5)
    assert s["wheel_load_mean_n"] == pytest.approx(5e4 + 450.0, rel=1e-3)
    assert s["wheel_load_rms_dynamic_n"] == pytest.approx(300 / np.sqrt(2), rel=2e-2)
    assert s["carbody_acc_z_level_db"] == pytest.approx(20 * np.log10(0.01 / np.sqrt(2) / 1e-6), abs=0.1)
    assert peak_frequency(np.ones(3), fs) != peak_frequency(np.ones(3), fs)  # nan for too short a record


def test_failed_run_is_recorded_and_the_others_go_on(tmp_path):
    """A run that leaves the track fails at once; it is recorded, the cached run is reused, and a
    rerun retries the failed one (its error file is replaced). An open 60 m track: a ring travels
    with the train, so no run leaves it."""
    open_track = apply_overrides(load_scenario(tiny_toml(tmp_path)), {"track": {"layout": "open", "length_m": 60.0}}, "test")
    text = scenario_to_toml(open_track, with_sources=False)
    ok = RunSpec(text, 20.0, 0.1, "x")
    bad = RunSpec(text, 2000.0, 0.1, "x")
    runs = tmp_path / "runs"
    runs.mkdir()
    Result({"time": np.zeros(3)}).save(runs / ok.file_name())  # a finished run
    out = run_campaign([ok, bad, ok], runs, workers=1, progress=False)
    assert [o.status for o in out] == ["cached", "failed", "cached"]
    err = json.loads((runs / bad.file_name()).with_suffix(".error.json").read_text())
    assert "leaves" in err["error"] and err["key"] == bad.key
    (runs / ok.file_name()).write_bytes(b"not hdf5")  # a damaged file is not trusted
    out = run_campaign([bad], runs, workers=1, progress=False)
    assert out[0].status == "failed"


# --- resuming a killed sweep ------------------------------------------------------------------


def _wait_for_result(runs: Path, proc: subprocess.Popen, timeout: float) -> Path:
    t0 = time.monotonic()
    while time.monotonic() - t0 < timeout:
        found = sorted(runs.glob("*.h5")) if runs.is_dir() else []
        if found:
            return found[0]
        if proc.poll() is not None:
            raise AssertionError(f"the sweep ended before a result appeared: {proc.communicate()}")
        time.sleep(0.1)
    raise AssertionError("no result file appeared")


@pytest.mark.parametrize("sig", [pytest.param(signal.SIGKILL, id="SIGKILL"), pytest.param(signal.SIGINT, id="SIGINT")])
def test_killed_sweep_resumes_with_finished_runs_cached(tmp_path, sig):
    """Kill a 3-run sweep (the whole process group: CLI and workers) after its first result file;
    the rerun reports that run as cached (file untouched) and completes the other two."""
    toml = tiny_toml(tmp_path)
    out = tmp_path / "out"
    args = ["sweep", str(toml), "--out", str(out), "--duration", "0.1", "--no-progress"]
    proc = rackfem_cli(*args, "--workers", "1", start_new_session=True)
    try:
        first = _wait_for_result(out / "runs", proc, timeout=240)
        stamp = first.stat().st_mtime_ns
        os.killpg(proc.pid, sig)
        proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()
    if sig == signal.SIGINT:
        assert proc.returncode == 130
    assert not (out / "sweep.json").exists()
    finished = {p.name for p in (out / "runs").glob("*.h5")}
    assert first.name in finished and len(finished) < 3
    rerun = subprocess.run([sys.executable, "-m", "rackfem", *args, "--workers", "2"], capture_output=True, text=True, timeout=300)
    assert rerun.returncode == 0, rerun.stderr
    rows = json.loads((out / "sweep.json").read_text())["runs"]
    status = {r["file"]: r["status"] for r in rows}
    assert len(status) == 3
    assert all(status[name] == "cached" for name in finished)
    assert sorted(status.values()).count("done") == 3 - len(finished)
    assert first.stat().st_mtime_ns == stamp
    assert f"{len(finished)} cached" in rerun.stdout
    assert all(r["mesh_force_mean_n"] > 0 for r in rows)


# --- a real Dask cluster ----------------------------------------------------------------------


def test_dask_cluster_gives_the_same_results_as_the_local_pool(tmp_path):
    """A 2-run sweep through ``--scheduler`` on a LocalCluster of 2 processes: bit-identical signals."""
    distributed = pytest.importorskip("distributed")
    from rackfem.cli.main import main

    toml = tiny_toml(tmp_path, speeds="20, 30")
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as cluster:
        assert main(["sweep", str(toml), "--out", str(tmp_path / "dask"), "--duration", "0.1", "--no-progress",
                     "--scheduler", cluster.scheduler_address]) == 0
    assert main(["sweep", str(toml), "--out", str(tmp_path / "local"), "--duration", "0.1", "--no-progress", "--workers", "2"]) == 0
    dask_rows = json.loads((tmp_path / "dask" / "sweep.json").read_text())["runs"]
    local_rows = json.loads((tmp_path / "local" / "sweep.json").read_text())["runs"]
    assert [r["status"] for r in dask_rows] == ["done", "done"]
    assert dask_rows == local_rows
    for row in dask_rows:
        a = Result.load(tmp_path / "dask" / "runs" / row["file"])
        b = Result.load(tmp_path / "local" / "runs" / row["file"])
        assert a.signals.keys() == b.signals.keys()
        for name in a.signals:
            np.testing.assert_array_equal(a[name], b[name], err_msg=name)


# --- headless regression simulations ----------------------------------------------------------


def test_regression_reference_mismatch_is_reported(tmp_path):
    from rackfem.campaigns.regress import CASES, compare, format_checks, reference_document

    case = CASES[0]
    doc = json.loads((Path(__file__).resolve().parents[1] / "regression" / f"{case.name}.json").read_text())
    values = {q: v["value"] for q, v in doc["quantities"].items()}
    assert all(c.ok for c in compare(case, values, doc))
    values["mesh_force_rms_dynamic_n"] *= 1.1
    checks = compare(case, values, doc)
    assert [c.quantity for c in checks if not c.ok] == ["mesh_force_rms_dynamic_n"]
    assert "FAIL" in format_checks(checks)
    assert set(reference_document(case, values, "test")["quantities"]) == set(doc["quantities"])
    out = subprocess.run([sys.executable, "-m", "rackfem", "regress", "--dir", str(tmp_path)], capture_output=True, text=True)
    assert out.returncode == 2 and "--update" in out.stderr


def test_regression_reference_mismatch_of_the_scenario_cases_is_reported():
    """The braking and gradient cases store their own quantities: each reference passes against its
    own values, and a 1 % change of one quantity fails that quantity alone (no simulation)."""
    from rackfem.campaigns.regress import CASES, compare, reference_document

    for case in (c for c in CASES if c.kind != "steady"):
        doc = json.loads((Path(__file__).resolve().parents[1] / "regression" / f"{case.name}.json").read_text())
        assert set(doc["quantities"]) == set(case.tolerances())
        assert set(reference_document(case, {q: v["value"] for q, v in doc["quantities"].items()}, "t")["quantities"]) == \
            set(doc["quantities"])
        values = {q: v["value"] for q, v in doc["quantities"].items()}
        assert all(c.ok for c in compare(case, values, doc))
        q = next(iter(values))
        values[q] *= 1.01
        assert [c.quantity for c in compare(case, values, doc) if not c.ok] == [q]


def test_regression_simulations_match_the_references():
    """The steady cases of rackfem.campaigns.regress.CASES (about 0.7 s simulated each, run in parallel) within
    the tolerances stored in tests/regression/*.json (the scenario cases: the slow test below)."""
    from rackfem.campaigns.regress import CASES, format_checks, run_regression

    checks = run_regression([c.name for c in CASES if c.kind == "steady"])
    print(format_checks(checks))
    assert len({c.case for c in checks}) >= 2
    assert all(c.ok for c in checks), format_checks(checks)


#: the cases of the scenario files, one slow test each (`-k curve_entry -m slow` runs one): brake_downhill 3.1 s simulated,
#: gradient_transition 2.4 s (the two together 75 s of wall in parallel at load 4 on 2 cores), rack_entry 1.9 s,
#: tightest_curve 2.5 s (25 s of wall alone at load 1.7), curve_entry 5.7 s at h = 5e-5 s (51 s of wall alone at load 1.3)
SCENARIO_CASES = ("brake_downhill", "gradient_transition", "rack_entry", "tightest_curve", "curve_entry")


def test_scenario_regression_cases_are_listed():
    """The slow tier below runs every scenario case of rackfem.campaigns.regress.CASES."""
    from rackfem.campaigns.regress import CASES

    assert sorted(c.name for c in CASES if c.kind != "steady") == sorted(SCENARIO_CASES)


@pytest.mark.slow
@pytest.mark.parametrize("name", SCENARIO_CASES)
def test_scenario_regression_simulation_matches_its_reference(name):
    """A case of a scenario file within the tolerances stored in tests/regression/<name>.json (one worker)."""
    from rackfem.campaigns.regress import format_checks, run_regression

    checks = run_regression([name], workers=1)
    print(format_checks(checks))
    assert {c.case for c in checks} == {name}
    assert all(c.ok for c in checks), format_checks(checks)


def test_study_expands_the_sweep_axes_into_studies():
    """`rackfem study` runs one OTPA study per combination of the swept gradient / mass / mesh level."""
    from rackfem.scenario import apply_overrides, default_scenario
    from rackfem.campaigns.otpa_study import study_variants

    s = apply_overrides(default_scenario(), {"sweep": {"gradient_permille": "60, 120", "carbody_mass_kg": "32000, 40000"}}, "t")
    variants = study_variants(s)
    assert [(v.track.gradient_permille, v.vehicle.carbody_mass_kg) for _, v in variants] == [
        (60.0, 32000.0), (60.0, 40000.0), (120.0, 32000.0), (120.0, 40000.0)]
    assert len({label for label, _ in variants}) == 4
    assert study_variants(default_scenario()) == [("", default_scenario())]


# --- a dead worker fails only its own run ---------------------------------------------------
def _square_or_die(x: int) -> int:
    """Worker task for the isolation test: x = -1 kills its own process (as the OOM killer
    or a segmentation fault inside Exudyn would)."""
    if x < 0:
        os.kill(os.getpid(), signal.SIGKILL)
    return x * x


def test_dead_worker_fails_only_its_own_run():
    """Two local workers, five tasks, the second one's process is SIGKILLed: that task fails
    with WorkerDiedError and the four others (before, beside and after it) give their
    results. With a plain ProcessPoolExecutor all unfinished tasks would fail with
    BrokenProcessPool."""
    from rackfem.campaigns.executor import IsolatedProcessExecutor, WorkerDiedError

    ex = IsolatedProcessExecutor(max_workers=2)
    try:
        futs = [ex.submit(_square_or_die, x) for x in (2, -1, 3, 4, 5)]
        results = []
        for f in futs:
            try:
                results.append(f.result(timeout=120))
            except WorkerDiedError as exc:
                results.append(str(exc))
    finally:
        ex.shutdown()
    assert results[0] == 4 and results[2:] == [9, 16, 25]
    assert "worker process died" in results[1]


@pytest.mark.skipif(not Path("/proc/self/status").exists(), reason="reads the Linux signal masks")
def test_meshing_keeps_python_signal_dispositions():
    """gmsh.initialize resets SIGPIPE to 'terminate' and replaces the SIGINT handler; after it a
    dead campaign worker (a broken pipe) killed the whole CI run with status 141. Our gmsh start
    keeps SIGPIPE ignored and Ctrl-C a KeyboardInterrupt (kernel masks read directly)."""
    import gmsh

    from rackfem.flex.meshing.gmsh_tools import gmsh_start

    def mask(key: str) -> int:
        text = Path("/proc/self/status").read_text()
        return int(text.split(key + ":")[1].split()[0], 16)

    # Python's own SIGINT handler, also when this process started with SIGINT ignored (a background
    # job of a non-interactive shell, where Python leaves it ignored)
    previous = signal.signal(signal.SIGINT, signal.default_int_handler)
    try:
        gmsh_start("signal-check", 0.01, 8)
        gmsh.finalize()
        assert mask("SigIgn") & (1 << (signal.SIGPIPE - 1)), "SIGPIPE no longer ignored"
        assert mask("SigCgt") & (1 << (signal.SIGINT - 1)), "SIGINT no longer caught by Python"
        assert signal.getsignal(signal.SIGINT) is signal.default_int_handler
    finally:
        signal.signal(signal.SIGINT, previous)
