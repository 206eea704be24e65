"""The rack train running on the FE track: load balance, mesh force, frequencies, divergence.

Short runs (a few tenths of a second) of the full rigid model; the long checks (time-step
convergence, hunting stability) are marked slow.
"""

from __future__ import annotations

import math
import subprocess
import sys

import exudyn as exu
import numpy as np
import pytest
from exudyn.utilities import MassPoint, NodePoint

from rackfem.gear.strub import StrubGeometry
from rackfem.scenario import apply_overrides, default_scenario
from rackfem.excitation.builder import SMOOTH
from rackfem.simulation.run import run_two_stage
from rackfem.vehicle.builder import GRAVITY_M_PER_S2

SHORT = {"solver": {"equilibrium_duration_s": 0.3, "run_in_s": 0.1},
         "irregularity": SMOOTH}  # the mechanics checks below run on the paper's smooth track


def short_scenario(**solver):
    over = {"solver": {**SHORT["solver"], **solver}, "irregularity": SHORT["irregularity"]}
    return apply_overrides(default_scenario(), over, "test")


@pytest.fixture(scope="module")
def run20():
    return run_two_stage(short_scenario(), 20.0 / 3.6, 0.4)


@pytest.fixture(scope="module")
def run30():
    return run_two_stage(short_scenario(), 30.0 / 3.6, 0.4)


def steady(result, name):
    keep = result.time >= result.attrs["run_in_s"]
    return result[name][keep]


def test_prestep_time_is_end_of_step():
    """Exudyn hands the pre-step the time at the end of the step and the state at its start.

    The coupling relies on this (it evaluates the prescribed pinion angle at t - h); a change in
    Exudyn would put the drive one step ahead of the state (0.5 mm of tooth approach at 20 km/h).
    """
    SC = exu.SystemContainer()
    mbs = SC.AddSystem()
    n = mbs.AddNode(NodePoint(referenceCoordinates=[0, 0, 0], initialVelocities=[1.0, 0, 0]))
    mbs.AddObject(MassPoint(nodeNumber=n, mass=1.0))
    seen = []

    def pre(mbs, t):
        seen.append((t, mbs.systemData.GetODE2Coordinates()[0]))
        return True

    mbs.SetPreStepUserFunction(pre)
    mbs.Assemble()
    s = exu.SimulationSettings()
    s.timeIntegration.numberOfSteps = 4
    s.timeIntegration.endTime = 0.4
    s.solution.file.write = False
    mbs.SolveDynamic(s)
    t, x = np.array(seen).T
    np.testing.assert_allclose(t, [0.1, 0.2, 0.3, 0.4])
    np.testing.assert_allclose(x, t - 0.1, atol=1e-12)


def test_static_load_balance_on_gradient(run20):
    """End of stage 1 (train held by the rack): sum of wheel normal forces plus the normal mesh
    component equals M g cos(theta) within 0.5 % (issue tolerance; measured below 0.1 %)."""
    s = default_scenario()
    mgc = s.vehicle.total_mass_kg * GRAVITY_M_PER_S2 * math.cos(s.track.gradient_rad)
    assert run20.attrs["stage1_load_balance_residual"] < 0.005
    wheels = sum(run20[f"wheel_{k}_normal_force"][0] for k in range(1, 9))
    assert (wheels + run20["pinion_mesh_force_z"][0]) / mgc == pytest.approx(1.0, abs=0.005)


def test_running_load_balance_and_mean_mesh_force(run20):
    """At 20 km/h, the mean mesh force equals M g sin(theta) / cos(alpha) plus the modelled running
    resistance (Davis term, through the line of action) within 2 % (issue tolerance); the vertical
    balance holds within 0.5 % on the mean."""
    s = default_scenario()
    v = s.vehicle
    theta = s.track.gradient_rad
    alpha = math.radians(s.rack.pressure_angle_deg)
    m = v.total_mass_kg
    resistance = m / 1000 * v.resistance_a_n_per_t
    expected = (m * GRAVITY_M_PER_S2 * math.sin(theta) + resistance) / math.cos(alpha)
    mean_mesh = steady(run20, "pinion_mesh_force").mean()
    print(f"mean mesh force {mean_mesh:.0f} N, expected {expected:.0f} N ({mean_mesh / expected - 1:+.2%})")
    assert mean_mesh == pytest.approx(expected, rel=0.02)
    wheels = sum(steady(run20, f"wheel_{k}_normal_force").mean() for k in range(1, 9))
    mgc = m * GRAVITY_M_PER_S2 * math.cos(theta)
    assert (wheels + steady(run20, "pinion_mesh_force_z").mean()) / mgc == pytest.approx(1.0, abs=0.005)
    assert steady(run20, "train_speed").mean() == pytest.approx(20 / 3.6, rel=1e-3)


@pytest.fixture(scope="module")
def run20_bogie():
    return run_two_stage(apply_overrides(short_scenario(), {"vehicle": {"pinion_mount": "bogie"}}, "test"), 20.0 / 3.6, 0.4)


@pytest.mark.parametrize("fixture, speed_kmh", [("run20", 20.0), ("run30", 30.0), ("run20_bogie", 20.0)])
def test_mesh_force_spectrum_peaks_at_mesh_frequency(request, fixture, speed_kmh):
    """The mesh-force spectrum peaks at a harmonic n v / p of the mesh frequency (55.6 Hz at 20 km/h,
    83.3 Hz at 30 km/h) within one frequency line of the 0.4 s record (2.5 Hz), and the second harmonic
    stands out as a local peak. With the pinion on the bogie (prescribed angle) the peak is the
    fundamental; with the pinion on its wheelset behind the compliant drive line the pinion's spin
    inertia on the mesh stiffness makes a mesh mode near 200 Hz, and the harmonic nearest it
    can dominate (the 4th at 20 km/h), while the fundamental still stands out."""
    r = request.getfixturevalue(fixture)
    x = steady(r, "pinion_mesh_force")
    x = x - x.mean()
    fs = r.sample_rate_hz
    n = 8 * len(x)  # zero padding for peak location; resolution is still 1 / T
    spec = np.abs(np.fft.rfft(x * np.hanning(len(x)), n))
    f = np.fft.rfftfreq(n, 1 / fs)
    f_mesh = speed_kmh / 3.6 / 0.1
    band = (f > 10) & (f < 500)
    f_peak = f[band][np.argmax(spec[band])]
    print(f"{speed_kmh} km/h: peak {f_peak:.1f} Hz, v/p = {f_mesh:.1f} Hz")
    harmonic = max(1, round(f_peak / f_mesh)) if fixture != "run20_bogie" else 1
    assert abs(f_peak - harmonic * f_mesh) <= fs / len(x)
    floor = np.median(spec[band])
    for order in (1, 2):
        near = (f > (order - 0.2) * f_mesh) & (f < (order + 0.2) * f_mesh)
        assert spec[near].max() > 5 * floor


def test_single_double_tooth_alternation(run20):
    """The mesh stiffness alternates between single and double contact; the share of time in
    double contact equals contact ratio - 1 (0.645) within 0.05 (sampling at 5 kHz of a 18 ms
    mesh period, and the pinion following the bogie pitch)."""
    k = steady(run20, "pinion_mesh_stiffness")
    state = steady(run20, "pinion_mesh_state")
    assert np.all(state == 1)  # driving flank only, no separation in steady running
    threshold = 0.5 * (k.min() + k.max())
    double = np.mean(k > threshold)
    ratio = StrubGeometry().contact_ratio
    assert k.max() / k.min() > 1.5
    assert double == pytest.approx(ratio - 1, abs=0.05)


def test_result_file_round_trip(run20, tmp_path):
    from rackfem.results.file import SIGNAL_UNITS, Result

    path = run20.save(tmp_path / "r.h5")
    back = Result.load(path)
    for name, unit in SIGNAL_UNITS.items():
        assert name in back.signals and back.units[name] == unit
        np.testing.assert_array_equal(back[name], run20[name])
    assert back.attrs["speed_kmh"] == 20.0 and "scenario_toml" in back.attrs
    assert not list(tmp_path.glob(".*tmp"))


def test_short_runs_pass_the_chatter_check(run20, run30, tmp_path):
    """The numerical chatter check (docs/model.md, "Numerical chatter check") on the smooth straight track:
    every wheel's band RMS far below the 0.02 Q0 limit (the excited track measured at most 0.001 Q0), the
    mesh force reported, the outcome kept through the result file."""
    import json

    from rackfem.results.file import Result
    from rackfem.simulation.stability import CHATTER_THRESHOLD

    for r in (run20, run30):
        check = json.loads(r.attrs["numerical_chatter_json"])
        assert r.attrs["numerical_chatter_passed"] is True and check["available"] and check["passed"]
        assert len(check["per_signal"]) == 8 and "pinion_mesh_force" in check["monitored"]
        assert check["max_ratio"] < 0.1 * CHATTER_THRESHOLD
        assert check["band_high_hz"] == pytest.approx(5000.0)  # the Nyquist frequency of the 1e-4 s step
    back = Result.load(run20.save(tmp_path / "r.h5"))
    assert back.attrs["numerical_chatter_json"] == run20.attrs["numerical_chatter_json"]
    assert bool(back.attrs["numerical_chatter_passed"]) is True


def test_diverging_run_reports_causes_and_leaves_no_file(tmp_path):
    """A step size far too large for the contact stiffness: exit code 1, a message saying the solver
    diverged (here: stage 1 does not settle, the wheels lose their load) and naming the likely
    causes (the time step against the contact stiffness), no result file."""
    scen = tmp_path / "diverge.toml"
    scen.write_text("[solver]\ntime_step_s = 2e-3\nequilibrium_duration_s = 0.1\n")
    out = tmp_path / "out.h5"
    proc = subprocess.run([sys.executable, "-m", "rackfem", "run", str(scen), "--speed", "20", "--duration", "0.2",
                           "--out", str(out), "--quiet"], capture_output=True, text=True, timeout=300)
    assert proc.returncode == 1
    assert "solver diverged" in proc.stderr and "Traceback" not in proc.stderr
    assert "time step" in proc.stderr and "contact" in proc.stderr and "solver.time_step_s" in proc.stderr
    assert not out.exists() and not list(tmp_path.glob("*.h5*"))


def test_bad_speed_is_a_user_error(tmp_path):
    from rackfem.cli.main import main

    assert main(["run", "--speed", "-5", "--out", str(tmp_path / "x.h5")]) == 2
    open_track = tmp_path / "open.toml"  # an open (finite) track must hold the run; a ring holds any run
    open_track.write_text('[track]\nlayout = "open"\nlength_m = 60.0\n')
    assert main(["run", str(open_track), "--speed", "20", "--duration", "60", "--out", str(tmp_path / "x.h5")]) == 2


@pytest.fixture(scope="module")
def step_pair():
    """The same short run at h = 1e-4 s (the default) and at h = 5e-5 s."""
    return (run_two_stage(short_scenario(), 20.0 / 3.6, 0.4), run_two_stage(short_scenario(time_step_s=5e-5), 20.0 / 3.6, 0.4))


@pytest.mark.slow
def test_time_step_convergence_of_the_wheel_loads(step_pair):
    """h = 1e-4 and h = 5e-5 agree in the mean wheel loads within 0.5 % (measured: 0.01 %)."""
    a, b = step_pair
    for k in range(1, 9):
        name = f"wheel_{k}_normal_force"
        assert steady(a, name).mean() == pytest.approx(steady(b, name).mean(), rel=0.005)


@pytest.mark.slow
@pytest.mark.xfail(strict=True, reason="known limitation, measured: at h = 1e-4 s the mesh-force RMS is 7022 N against "
                   "6594 N at 5e-5 s (+6.5 %, all above 500 Hz): the staggered mesh force's half-step predictor leaves "
                   "the rack bars' 491 Hz mode with negative damping (docs/performance.md, 'Time-step convergence of the default model'); "
                   "strict, so a fix of the coupling shows here")
def test_time_step_convergence_of_the_mesh_force(step_pair):
    """h = 1e-4 and h = 5e-5 agree in the mesh force RMS within 2 %."""
    rms = [np.std(steady(r, "pinion_mesh_force")) for r in step_pair]
    assert rms[0] == pytest.approx(rms[1], rel=0.02)


@pytest.mark.slow
def test_released_wheelset_is_recentred_at_35kmh():
    """A wheelset released 4 mm off centre at 35 km/h is re-centred by its conical profile.

    Hunting-stable means the lateral motion decays instead of growing to a flange-to-flange limit
    cycle: after 2 s (19 m, about 1.6 kinematic wavelengths 2 pi sqrt(r0 e / gamma) = 12.2 m) the
    remaining amplitude must be below a third of the release offset, and no flange contact
    (lateral displacement beyond the 9 mm clearance) may occur.
    """
    r = run_two_stage(short_scenario(), 35.0 / 3.6, 2.0, wheelset_lateral_offsets_m=[0.004, 0.0, 0.0, 0.0])
    y = r["wheelset_1_lateral_displacement"]
    t = r.time
    late = t > t[-1] - 0.5
    print(f"lateral: start {y[0] * 1e3:.2f} mm, max {np.abs(y).max() * 1e3:.2f} mm, last 0.5 s max {np.abs(y[late]).max() * 1e3:.3f} mm")
    assert y[0] == pytest.approx(0.004, abs=2e-4)
    assert np.abs(y).max() < 0.009
    assert np.abs(y[late]).max() < 0.004 / 3


def test_polygonal_wheel_excites_its_order_frequency():
    """A 10th-order polygonal wheel (0.1 mm) at 20 km/h excites its wheel load at 10 v / (2 pi r0)
    = 23.3 Hz: the largest spectral line of wheel 1's normal force between 5 and 45 Hz lies within
    one line (2.5 Hz) of it, and the fluctuation exceeds the smooth wheel's."""
    smooth = run_two_stage(short_scenario(), 20.0 / 3.6, 0.4)
    s = apply_overrides(short_scenario(), {"irregularity": {"polygon_wheel": 1, "polygon_order": 10, "polygon_amplitude_m": 1e-4}}, "test")
    r = run_two_stage(s, 20.0 / 3.6, 0.4)
    x = steady(r, "wheel_1_normal_force")
    x = x - x.mean()
    n = 8 * len(x)
    spec = np.abs(np.fft.rfft(x * np.hanning(len(x)), n))
    f = np.fft.rfftfreq(n, 1 / r.sample_rate_hz)
    band = (f > 5) & (f < 45)
    f_expected = 10 * (20 / 3.6) / (2 * np.pi * s.contact.wheel_radius_m)
    assert abs(f[band][np.argmax(spec[band])] - f_expected) <= r.sample_rate_hz / len(x)
    assert x.std() > 2 * np.std(steady(smooth, "wheel_1_normal_force"))
