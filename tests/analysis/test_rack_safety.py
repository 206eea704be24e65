"""Rack-specific safety indices against hand calculations and closed forms.

Tolerances: the indices are closed-form arithmetic, so a hand value computed with the same
formula in another form (e.g. sin(atan(1/4)) = 1/sqrt(17)) must agree to round-off (1e-12
relative). The sliding mean integrates a sampled sine with the trapezoidal rule: its error is
about (ds k)^2 / 12 relative (ds = 2 mm, k = 2 pi / 5 m: 7e-7), hence 2e-6 absolute on a
0.3 amplitude.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from rackfem.analysis import rack_safety as rs
from rackfem.gear.strub import StrubGeometry
from rackfem.results.file import Result
from rackfem.scenario import default_scenario
from rackfem.vehicle.builder import GRAVITY_M_PER_S2

SQ17 = math.sqrt(17.0)  # Strub: tan(alpha) = 1/4, so sin = 1/sqrt(17), cos = 4/sqrt(17)
ALPHA = math.atan(0.25)


def test_static_pinion_lift_and_safety_by_hand():
    """A pinion on its wheelset, standing, with 60 kN normal tooth force and mu = 0.2.

    The mount's weight share W = 110 kN: the frictionless mesh lifts by F_n sin(alpha), the two
    wheels carry W - F_n sin(alpha). By hand: F_lift = 60 kN (1 + 4 x 0.2) / sqrt(17) = 26.194 kN,
    F_hold = W, S = 110 sqrt(17) / (60 x 1.8) = 4.19946, margin 83.806 kN.
    """
    fn, w, mu = 60e3, 110e3, 0.2
    fz = fn / SQ17
    wheels = np.array([(w - fz) / 2, (w - fz) / 2])
    lift = rs.lift_force_n(fn, ALPHA, mu, +1)
    assert lift == pytest.approx(fn * 1.8 / SQ17, rel=1e-12)
    assert lift == pytest.approx(26194.0, abs=1.0)
    hold = rs.hold_down_force_n(wheels, fz)
    assert hold == pytest.approx(w, rel=1e-12)
    s = rs.climb_out_safety(hold, lift)
    assert s == pytest.approx(110.0 * SQ17 / (60.0 * 1.8), rel=1e-12)
    assert s == pytest.approx(4.19946, abs=1e-5)
    assert rs.climb_out_margin_n(hold, lift) == pytest.approx(w - fn * 1.8 / SQ17, rel=1e-12)
    # recess: friction holds down, F_n (1 - 0.8) / sqrt(17)
    assert rs.lift_force_n(fn, ALPHA, mu, -1) == pytest.approx(fn * 0.2 / SQ17, rel=1e-12)
    # a clamp adds to the hold-down; the tooth force that lifts the mount (S = 1) is W / lift factor
    assert rs.hold_down_force_n(wheels, fz, 20e3) == pytest.approx(w + 20e3, rel=1e-12)
    f_crit = w / rs.lift_factor(ALPHA, mu)
    assert rs.climb_out_safety(w, rs.lift_force_n(f_crit, ALPHA, mu)) == pytest.approx(1.0, rel=1e-12)
    assert rs.climb_out_safety(w, 0.0) == math.inf  # separated flanks lift nothing


@pytest.mark.parametrize("omega, x_c, expect", [
    (+2.0, +0.02, +1.0),   # driving uphill, approach (uphill of the pitch point)
    (+2.0, -0.02, -1.0),   # driving uphill, recess
    (-2.0, -0.02, +1.0),   # braking downhill, approach (downhill of the pitch point)
    (-2.0, +0.02, -1.0),   # braking downhill, recess
])
def test_friction_sign_against_rolling_kinematics(omega, x_c, expect):
    """The sign convention against the sliding velocity of the pinion's material point.

    Independent of the derivation: the pinion rolls on the rack (centre at (r theta, r),
    rotation about +y, x uphill, z up); the material point at the contact at time 0 is followed
    by finite differences, its vertical velocity relative to the fixed rack is v_z, and friction
    on the pinion opposes it: its vertical part has the sign of -v_z.
    """
    r, h = 0.35, 1e-7
    contact = np.array([x_c, 0.01 * np.sign(x_c)])  # any point near the pitch point (0, 0)
    rel0 = contact - np.array([0.0, r])

    def point(t):
        th = omega * t
        rot = np.array([[math.cos(th), math.sin(th)], [-math.sin(th), math.cos(th)]])  # rotation about +y in (x, z)
        return np.array([r * th, r]) + rot @ rel0

    v = (point(h) - point(-h)) / (2 * h)
    assert abs(v[0] - omega * contact[1]) < 1e-6 and abs(v[1] + omega * x_c) < 1e-6  # v = omega (z_c, -x_c)
    assert rs.friction_sign(x_c, omega) == expect == -np.sign(v[1])


def test_nadal_limit_at_en14363_flange():
    """(tan 70 - 0.36) / (1 + 0.36 tan 70) = 2.387477 / 1.989092 = 1.200285 (EN 14363: 1.2)."""
    assert rs.nadal_limit(math.radians(70.0), 0.36) == pytest.approx(1.200285, abs=1e-6)
    assert rs.nadal_limit(math.radians(70.0), 0.0) == pytest.approx(math.tan(math.radians(70.0)), rel=1e-12)


def test_y_over_q_sliding_mean_of_a_sine():
    """(Y/Q)(s) = 0.1 + 0.3 sin(k s): the mean over [c - 1, c + 1] m is 0.1 + 0.3 sin(k c) sin(k) / k."""
    fs, v, lam = 5000.0, 10.0, 5.0
    t = np.arange(int(3.0 * fs)) / fs
    s = v * t
    k = 2 * math.pi / lam
    q = np.full_like(s, 50e3)
    y = q * (0.1 + 0.3 * np.sin(k * s))
    out = rs.y_over_q_en14363(y, q, s, fs, lowpass_hz=None)
    c = out["centres_m"]
    assert c[0] == pytest.approx(1.0) and np.allclose(np.diff(c), 0.5)
    assert c[-1] <= s[-1] - 1.0 + 1e-9
    expect = 0.1 + 0.3 * np.sin(k * c) * math.sin(k) / k
    assert np.max(np.abs(out["y_over_q_2m"] - expect)) < 2e-6
    assert out["max_abs_all"] == pytest.approx(np.max(np.abs(expect)), abs=2e-6)


def test_sliding_mean_is_exact_for_a_linear_signal_on_uneven_spacing():
    s = np.cumsum(np.r_[0.0, np.random.default_rng(1).uniform(0.001, 0.02, 2000)])
    centres, means = rs.sliding_mean_over_distance(3.0 + 0.5 * s, s)
    assert np.allclose(means, 3.0 + 0.5 * centres, rtol=0, atol=1e-12)


def test_dq_over_q_of_a_sine():
    fs = 1000.0
    t = np.arange(2000) / fs
    q0 = 50e3
    q = q0 * (1.0 - 0.3 * np.sin(2 * math.pi * 1.0 * t))
    out = rs.dq_over_q(q[:, None], fs, static_load_n=q0, lowpass_hz=None)
    assert out["max_all"] == pytest.approx(0.3, abs=1e-6)


def test_dq_over_q_maxima_leave_out_the_filter_ends():
    """At a record's end the zero-phase filter's odd extension pins the filtered force to the raw
    sample: a 40 % unloading in the last sample would read as dQ/Q = 0.4. The maxima leave out two
    periods of the 20 Hz low-pass at each end (0.1 s); the same drop inside the record, held for
    0.2 s (well above the filter's time constant), is kept, within the step overshoot of a 4th-order
    Butterworth (below 11 %)."""
    fs, q0 = 5000.0, 50e3
    q = np.full((10000, 1), q0)
    q[-1] = 0.6 * q0
    out = rs.dq_over_q(q, fs, static_load_n=q0)
    assert out["dq_over_q"][-1, 0] == pytest.approx(0.4, abs=1e-6)  # pinned (to the finite padding's 1e-7)
    assert out["max_all"] <= 0.008 * 0.4  # an edge transient decays to 0.8 % in two periods (filter_interior)
    inside = np.full((10000, 1), q0)
    inside[4000:5000] = 0.6 * q0
    assert 0.4 <= rs.dq_over_q(inside, fs, static_load_n=q0)["max_all"] <= 0.4 * 1.1


def test_dq_over_q_against_the_static_load_sees_a_quasi_static_unloading():
    """A wheel held at 30 % of the static load (a curve's or a twist's unloading) has no dynamic
    unloading about its own mean, but dQ/Q = 0.7 against the static load: the index fails."""
    sc = default_scenario()
    res = _static_result(False)
    q_static = rs.nominal_static_wheel_load_n(sc)
    res.signals["wheel_1_normal_force"] = np.full(res.signals["time"].shape, 0.3 * q_static)
    dq = rs.rack_safety_indices(res, sc)["dq_over_q"]
    assert dq["max"] == pytest.approx(0.0, abs=1e-9)
    assert dq["max_against_static"] == pytest.approx(0.7, abs=1e-9)
    assert dq["max_against_static_per_wheel"][0] == pytest.approx(0.7, abs=1e-9)
    assert dq["passed"] is False


def test_engagement_depth_and_contact_ratio_limit():
    """Working depth 1.4 m = 44.563 mm; lift 5 mm leaves 39.563 mm. The contact ratio with a lift,
    against a coordinate construction: the line of action through the shifted pitch point, cut
    by the rack tip line and by the pinion tip circle (quadratic solved numerically)."""
    g = StrubGeometry()
    m = g.module_m
    assert rs.working_depth_m(g) == pytest.approx(1.4 * m, rel=1e-12)
    assert rs.engagement_depth_m(0.005, g) == pytest.approx(1.4 * m - 0.005, rel=1e-12)
    assert rs.contact_ratio_at_lift(g, 0.0) == pytest.approx(g.contact_ratio, rel=1e-12)
    assert rs.contact_ratio_at_lift(g, 0.0, "involute") == pytest.approx(g.contact_ratio_involute_limited, rel=1e-12)
    a, r, ra, ha = g.pressure_angle_rad, g.pitch_radius_m, g.tip_radius_m, g.rack_addendum_m
    n = np.array([math.cos(a), math.sin(a)])
    for dz in (0.0, 0.004, 0.010):
        p = np.array([0.0, dz])                    # pitch point: r below the lifted centre
        o = np.array([0.0, r + dz])
        d_tip_line = (ha - p[1]) / n[1]            # rack tip line z = h_a
        # |p + d n - o|^2 = ra^2  ->  d^2 + 2 d n.(p - o) + |p - o|^2 - ra^2 = 0, the root with d < 0
        roots = np.roots([1.0, 2 * n @ (p - o), (p - o) @ (p - o) - ra * ra])
        d_tip_circle = float(np.min(roots.real))
        eps = (d_tip_line - d_tip_circle) / g.base_pitch_m
        assert rs.contact_ratio_at_lift(g, dz) == pytest.approx(eps, rel=1e-9)
    lift1 = rs.lift_at_contact_ratio_m(g, 1.0)
    assert lift1 == pytest.approx((g.approach_length_m - (g.base_pitch_m - g.recess_length_m)) * math.sin(a), rel=1e-12)
    assert lift1 == pytest.approx(0.015186, abs=1e-6)
    assert rs.contact_ratio_at_lift(g, lift1) == pytest.approx(1.0, rel=1e-12)
    assert rs.contact_ratio_at_lift(g, lift1, "involute") == pytest.approx(1.0, rel=1e-12)
    assert rs.engagement_limit_m(g) == pytest.approx(1.4 * m - lift1, rel=1e-12)


def test_tooth_force_utilisation():
    assert rs.tooth_force_utilisation([10e3, 120e3, 90e3], 150e3) == pytest.approx(0.8, rel=1e-12)
    with pytest.raises(ValueError):
        rs.tooth_force_utilisation([1.0], 0.0)


def test_mount_wheels():
    assert rs.mount_wheels("wheelset", 2, 1) == [3, 4]
    assert rs.mount_wheels("bogie", 2, 2) == [5, 6, 7, 8]


def _static_result(with_lift: bool) -> Result:
    """A standing-pinion record (constant forces, moving train) of the default vehicle."""
    fs, n = 1000.0, 3000
    t = np.arange(n) / fs
    fn, w = 60e3, 110e3
    fz = fn / SQ17
    sig = {"time": t, "pinion_mesh_force": np.full(n, fn), "pinion_mesh_force_z": np.full(n, fz),
           "pinion_mesh_force_x": np.full(n, fn * 4 / SQ17), "train_speed": np.full(n, 5.0)}
    for k in range(1, 9):
        q = (w - fz) / 2 if k in (3, 4) else 54e3
        sig[f"wheel_{k}_normal_force"] = np.full(n, q)
        sig[f"wheel_{k}_lateral_force"] = np.full(n, 0.1 * q)
    if with_lift:
        sig[rs.PINION_LIFT_SIGNAL] = 0.002 * np.sin(2 * math.pi * t)
    return Result(signals=sig, attrs={"sample_rate_hz": fs, "run_in_s": 0.5})


def test_indices_from_a_result():
    sc = default_scenario()
    assert sc.vehicle.pinion_mount == "wheelset" and sc.vehicle.pinion_wheelset == 2
    mu = sc.safety.tooth_friction_coefficient
    out = rs.rack_safety_indices(_static_result(False), sc)
    co = out["climb_out"]
    assert co["mount_wheels"] == [3, 4]
    assert co["safety_min"] == pytest.approx(110.0 * SQ17 / (60.0 * (1 + 4 * mu)), rel=1e-12)
    assert co["passed"] is True and co["limit"] == sc.safety.min_climb_out_safety
    assert out["engagement"]["available"] is False and rs.PINION_LIFT_SIGNAL in out["engagement"]["reason"]
    assert out["tooth_force"]["utilisation"] == pytest.approx(60e3 / sc.safety.rack_rated_force_n, rel=1e-12)
    assert out["y_over_q"]["max_abs"] == pytest.approx(0.1, rel=1e-9)
    assert out["y_over_q"]["nadal_limit"] == pytest.approx(1.200285, abs=1e-6)
    assert out["dq_over_q"]["max"] == pytest.approx(0.0, abs=1e-9)
    q_static = sc.vehicle.total_mass_kg * GRAVITY_M_PER_S2 * math.cos(sc.track.gradient_rad) / 8
    assert out["dq_over_q"]["static_wheel_load_n"] == pytest.approx(q_static, rel=1e-12)
    q_min = min(54e3, (110e3 - 60e3 / SQ17) / 2)
    assert out["dq_over_q"]["max_against_static"] == pytest.approx((q_static - q_min) / q_static, abs=1e-9)
    assert out["record_length_s"] == pytest.approx(2.5, abs=1e-3)
    assert out["tooth_force"]["max_n"] == out["tooth_force"]["p9985_n"] == pytest.approx(60e3)
    # a file without the vertical mesh force: sin(alpha) F_n, the mesh model's own value
    old = _static_result(False)
    del old.signals["pinion_mesh_force_z"]
    assert rs.rack_safety_indices(old, sc)["climb_out"]["safety_min"] == pytest.approx(co["safety_min"], rel=1e-12)
    lifted = rs.rack_safety_indices(_static_result(True), sc)["engagement"]
    g = StrubGeometry.from_rack_parameters(sc.rack)
    assert lifted["available"] is True
    assert lifted["depth_min_m"] == pytest.approx(rs.working_depth_m(g) - 0.002, abs=1e-8)
    assert lifted["passed"] is True


def test_y_over_q_downhill_and_with_a_standstill():
    """Running downhill (negative train_speed) gives the same Y/Q as uphill; samples at standstill
    carry no track length and are left out, so a stop in the record changes nothing."""
    sc = default_scenario()
    up = _static_result(False)
    n = up.time.size
    ratio = 0.1 + 0.05 * np.sin(2 * math.pi * 5.0 * up.time / 5.0)  # 5 m wavelength at 5 m/s
    for k in range(1, 9):
        up.signals[f"wheel_{k}_lateral_force"] = ratio * up.signals[f"wheel_{k}_normal_force"]
    ref = rs.rack_safety_indices(up, sc)["y_over_q"]
    down = Result(signals={**up.signals, "train_speed": -up.signals["train_speed"]}, attrs=up.attrs)
    assert rs.rack_safety_indices(down, sc)["y_over_q"]["max_abs"] == pytest.approx(ref["max_abs"], rel=1e-12)
    stop = np.ones(n)
    stop[1500:1800] = 0.0  # 0.3 s at standstill: the forces there do not enter
    sig = {k: (v.copy() if isinstance(v, np.ndarray) else v) for k, v in up.signals.items()}
    sig["train_speed"] = up.signals["train_speed"] * stop
    for k in range(1, 9):
        sig[f"wheel_{k}_lateral_force"][1500:1800] = 0.9 * sig[f"wheel_{k}_normal_force"][1500:1800]
    stopped = rs.rack_safety_indices(Result(signals=sig, attrs=up.attrs), sc)["y_over_q"]
    assert stopped["max_abs"] < 0.16 and stopped["windows"] < ref["windows"]
