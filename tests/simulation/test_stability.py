"""The numerical chatter check (rackfem.simulation.stability) on synthetic step-rate forces.

Threshold reasoning (docs/model.md, "Numerical chatter check"): the checked ratio is the RMS of a
wheel normal force above 1.5 kHz over 0.1 s windows, divided by the static wheel load Q0. Measured
at h = 1e-4 s the healthy runs (excited straight track at 20, 30 and 35 km/h, flexible wheelsets,
tightest curve, braking, rack entry, gradient transition, curve entry before its instability and at
h = 5e-5 s) stay at or below 0.0025 (the first window of a run); the unstable curve entry saturates
at 0.55-0.61. The limit 0.02 lies 8 x above the first and 28 x below the second. The synthetic signals below reproduce the two situations with
the same ratios, and the filter's response is checked against its analytic value.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from rackfem.simulation.stability import (CHATTER_BAND_LOW_HZ, CHATTER_THRESHOLD, band_rms_windows, chatter_check,
                                          chatter_summary)

H_S = 1e-4          # the default step: 10 kHz step rate
Q0_N = 54_000.0     # the rack car's static wheel load M g cos(theta) / 8
FS_HZ = 1.0 / H_S


def _time(duration_s: float) -> np.ndarray:
    return np.arange(int(round(duration_s * FS_HZ))) * H_S


def _butterworth_power_gain(f_hz: float) -> float:
    """|H(f)|^2 of the digital 4th-order Butterworth high-pass (bilinear transform, corner prewarped) applied
    forward and backward: 1 / (1 + (tan(pi fc / fs) / tan(pi f / fs))^8)."""
    return 1.0 / (1.0 + (math.tan(math.pi * CHATTER_BAND_LOW_HZ / FS_HZ) / math.tan(math.pi * f_hz / FS_HZ)) ** 8)


def _healthy(t: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """A wheel load with the content of a healthy run: slow load changes and resonances far above the
    band RMS a run has in the band (0.1 Q0 at 2 Hz, 0.05 Q0 at 166 Hz, 0.02 Q0 at the 1.0 kHz peak the
    measured spectra show) and broadband noise of 0.002 Q0 RMS over the whole 0-5 kHz."""
    x = Q0_N * (1.0 + 0.1 * np.sin(2 * math.pi * 2.0 * t) + 0.05 * np.sin(2 * math.pi * 166.0 * t)
                + 0.02 * np.sin(2 * math.pi * 1000.0 * t))
    return x + 0.002 * Q0_N * rng.standard_normal(len(t))


def test_band_rms_of_a_sine_is_its_filtered_rms():
    """A 2 kHz sine of amplitude A: window RMS A / sqrt(2) |H(2 kHz)|^2 (0.945 of it), to 1e-3 (the
    windows are whole numbers of periods; the ends, where the zero-phase filter starts, are skipped)."""
    t = _time(1.0)
    a = 0.3 * Q0_N
    centres, rms = band_rms_windows(Q0_N + a * np.sin(2 * math.pi * 2000.0 * t), FS_HZ)
    inner = (centres > 0.1) & (centres < 0.9)
    np.testing.assert_allclose(rms[inner], a / math.sqrt(2) * _butterworth_power_gain(2000.0), rtol=1e-3)


def test_components_below_the_band_are_rejected():
    """0.5 Q0 at 500 Hz (the top of the analysis band) leaves 0.5 / sqrt(2) |H(500 Hz)|^2 = 3.1e-5 Q0,
    650 x below the limit; a constant load leaves nothing."""
    t = _time(1.0)
    centres, rms = band_rms_windows(Q0_N + 0.5 * Q0_N * np.sin(2 * math.pi * 500.0 * t), FS_HZ)
    inner = (centres > 0.1) & (centres < 0.9)
    expected = 0.5 / math.sqrt(2) * _butterworth_power_gain(500.0)
    np.testing.assert_allclose(rms[inner] / Q0_N, expected, rtol=1e-2)
    assert expected < CHATTER_THRESHOLD / 600
    _, rms0 = band_rms_windows(np.full(len(t), Q0_N), FS_HZ)
    assert np.max(rms0) < 1e-9 * Q0_N


def test_healthy_broadband_signal_passes():
    """The healthy synthetic load: band RMS ~ 0.002 sqrt(0.7) Q0 = 0.0017 Q0 from the noise (the
    1 kHz peak adds 0.02 x 0.027 / sqrt(2) = 4e-4 Q0), i.e. the largest measured healthy level; passes."""
    rng = np.random.default_rng(1)
    t = _time(2.0)
    check = chatter_check({f"wheel_{k}_normal_force": _healthy(t, rng) for k in (1, 2)}, H_S, Q0_N)
    assert check.available and check.passed
    assert 0.001 < check.max_ratio < 0.0025
    assert check.first_signal is None and check.first_time_s is None
    assert "warning" not in chatter_summary(check.as_dict()).lower()


def test_growing_2khz_oscillation_is_flagged_where_it_crosses_the_limit():
    """A 2.04 kHz oscillation growing as exp(t / 0.15 s) from 1e-4 Q0 (the growth measured on the
    unstable curve entry: x 57 in 0.6 s), saturating at 0.8 Q0, added to a healthy load. Its band RMS
    0.95 A / sqrt(2) reaches 0.02 Q0 at t = 0.15 ln(0.02 sqrt(2) / (0.95 1e-4)) = 0.86 s; the first
    flagged window is within one window (0.1 s) of it, and the signal named is the growing one."""
    rng = np.random.default_rng(2)
    t = _time(2.0)
    amplitude = np.minimum(1e-4 * Q0_N * np.exp(t / 0.15), 0.8 * Q0_N)
    bad = _healthy(t, rng) + amplitude * np.sin(2 * math.pi * 2040.0 * t)
    check = chatter_check({"wheel_2_normal_force": _healthy(t, rng), "wheel_3_normal_force": bad}, H_S, Q0_N, t0_s=0.0)
    crossing_s = 0.15 * math.log(CHATTER_THRESHOLD * math.sqrt(2) / (_butterworth_power_gain(2040.0) * 1e-4))
    assert not check.passed
    assert check.first_signal == "wheel_3_normal_force"
    assert abs(check.first_time_s - crossing_s) < 0.1
    assert check.max_signal == "wheel_3_normal_force"
    assert check.max_ratio == pytest.approx(0.8 / math.sqrt(2) * _butterworth_power_gain(2040.0), rel=0.02)
    assert check.per_signal["wheel_2_normal_force"] < CHATTER_THRESHOLD
    line = chatter_summary(check.as_dict())
    assert "wheel_3_normal_force" in line and "time_step_s = 5e-5" in line


def test_monitored_signals_are_reported_not_checked():
    t = _time(1.0)
    mesh = Q0_N * (1.0 + 0.1 * np.sin(2 * math.pi * 2000.0 * t))
    check = chatter_check({"wheel_1_normal_force": np.full(len(t), Q0_N)}, H_S, Q0_N, monitored={"pinion_mesh_force": mesh})
    assert check.passed and check.max_signal == "wheel_1_normal_force" and check.max_ratio < 1e-9
    assert "passed" in chatter_summary(check.as_dict())
    assert check.monitored["pinion_mesh_force"] == pytest.approx(0.1 / math.sqrt(2) * _butterworth_power_gain(2000.0), rel=0.02)
    assert "pinion_mesh_force" not in check.per_signal


def test_a_step_rate_without_the_band_or_a_short_record_is_not_checked():
    slow = chatter_check({"wheel_1_normal_force": np.zeros(1000)}, 5e-4, Q0_N)  # 2 kHz step rate: Nyquist 1 kHz
    assert not slow.available and slow.passed and "step rate" in slow.reason
    short = chatter_check({"wheel_1_normal_force": np.zeros(500)}, H_S, Q0_N)  # 0.05 s < one window
    assert not short.available and short.passed and "window" in short.reason
    assert "not done" in chatter_summary(short.as_dict())


#: curve_entry (R = 60 m through the 35 m transition, flange contact) started 24 m further up the line
#: (study.start_position_m 8 -> 32 m): the front bogie reaches the curve 2.9 s sooner. Measured at h = 1e-4 s:
#: wheel 3 above the limit from 2.7 s, 0.41-0.59 from 3.3 s on (the full scenario: from 5.55 s); at h = 5e-5 s
#: at most 0.0012 (the first window, the start of the running stage). 2.5 s after the 1 s run-in.
CURVE_ENTRY_SHIFT = {"study": {"start_position_m": 32.0}}


@pytest.fixture(scope="module")
def curve_entry_pair():
    from pathlib import Path

    from rackfem.scenario import apply_overrides, load_scenario
    from rackfem.simulation.run import run_two_stage

    base = load_scenario(Path(__file__).resolve().parents[2] / "scenarios" / "curve_entry.toml")

    def run(h_s: float):
        sc = apply_overrides(base, {**CURVE_ENTRY_SHIFT, "solver": {"time_step_s": h_s}}, "test")
        return run_two_stage(sc, 30.0 / 3.6, 2.5)

    return run(1e-4), run(5e-5)


@pytest.mark.slow
def test_curve_entry_chatter_is_flagged_at_1e4_and_not_at_5e5(curve_entry_pair, caplog):
    """The unstable curve entry at h = 1e-4 s is flagged (the result still written, with the flag, a warning
    and a note in the rack safety indices); the same run at h = 5e-5 s passes with a 16 x margin."""
    import json

    coarse, fine = curve_entry_pair
    bad = json.loads(coarse.attrs["numerical_chatter_json"])
    good = json.loads(fine.attrs["numerical_chatter_json"])
    assert coarse.attrs["numerical_chatter_passed"] is False and bad["available"]
    assert bad["first_signal"] in ("wheel_2_normal_force", "wheel_3_normal_force")
    assert 2.0 < bad["first_time_s"] < 3.3  # measured 2.7 s
    assert bad["max_ratio"] > 10 * CHATTER_THRESHOLD  # measured 0.5
    assert any("numerical chatter" in n for n in json.loads(coarse.attrs["rack_safety_json"])["notes"])
    assert fine.attrs["numerical_chatter_passed"] is True and good["band_high_hz"] == pytest.approx(10_000.0)
    assert good["max_ratio"] < 0.1 * CHATTER_THRESHOLD  # measured 0.0012


@pytest.mark.slow
def test_curve_entry_converged_at_5e5_against_2_5e5(curve_entry_pair):
    """The step the curve entry runs at (5e-5 s, scenarios/curve_entry.toml) against half of it, on the same
    shortened entry (flange contact on both wheelsets of the front bogie). Measured: the Y/Q 2 m and dQ/Q
    (against the static load) maxima of every wheel within 1.6e-4, the wheelsets' lateral positions over the
    last 0.5 s within 0.3 um, the mean mesh force within 0.2 N, the climb-out minimum 2.897 / 2.920 (0.8 %).
    Tolerances: the indices to 0.01 (the two decimals they are judged by against Nadal's 1.20 and dQ/Q's
    0.6), the positions and the mean mesh force to 0.5 % (the criterion of the time-step table for mean
    loads), the climb-out minimum to 2 % (a single-sample peak of the mesh force, whose content above
    500 Hz converges more slowly: docs/performance.md)."""
    import json
    from pathlib import Path

    from rackfem.analysis import rack_safety as rs
    from rackfem.scenario import apply_overrides, load_scenario
    from rackfem.simulation.run import run_two_stage

    base = load_scenario(Path(__file__).resolve().parents[2] / "scenarios" / "curve_entry.toml")
    sc = apply_overrides(base, {**CURVE_ENTRY_SHIFT, "solver": {"time_step_s": 2.5e-5}}, "test")
    half = run_two_stage(sc, 30.0 / 3.6, 2.5)
    _, fine = curve_entry_pair

    def indices(res):
        t = np.asarray(res.time)
        keep = t >= res.attrs["run_in_s"] - 1e-12
        fs = float(res.sample_rate_hz)
        q = np.column_stack([np.asarray(res[f"wheel_{k}_normal_force"])[keep] for k in range(1, 9)])
        y = np.column_stack([np.asarray(res[f"wheel_{k}_lateral_force"])[keep] for k in range(1, 9)])
        v = np.asarray(res["train_speed"])[keep]
        d = np.concatenate([[0.0], np.cumsum(0.5 * (v[1:] + v[:-1]) / fs)])
        late = t[keep] >= t[-1] - 0.5
        return {"yq": np.atleast_1d(rs.y_over_q_en14363(y, q, d, fs)["max_abs"]),
                "dq": rs.dq_over_q(q, fs, static_load_n=np.full(8, rs.nominal_static_wheel_load_n(sc)))["max"],
                "lat": np.array([np.mean(np.asarray(res[f"wheelset_{n}_lateral_displacement"])[keep][late])
                                 for n in range(1, 5)]),
                "mesh": float(np.mean(np.asarray(res["pinion_mesh_force"])[keep])),
                "climb": json.loads(res.attrs["rack_safety_json"])["climb_out"]["safety_min"]}

    a, b = indices(fine), indices(half)
    assert half.attrs["numerical_chatter_passed"] is True
    np.testing.assert_allclose(a["yq"], b["yq"], rtol=0, atol=0.01)
    np.testing.assert_allclose(a["dq"], b["dq"], rtol=0, atol=0.01)
    np.testing.assert_allclose(a["lat"], b["lat"], rtol=0.005)
    assert a["mesh"] == pytest.approx(b["mesh"], rel=0.005)
    assert a["climb"] == pytest.approx(b["climb"], rel=0.02)
