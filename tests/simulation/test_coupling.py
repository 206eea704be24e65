"""Where and how the wheel-rail forces act on a yawed wheelset (rackfem.simulation.coupling, both paths).

The rail is straight along x, so its contact normal ``n = (0, -side sin(delta), cos(delta))`` and the creep
directions ``t_x = (1, 0, 0)``, ``t_y = (0, cos(delta), side sin(delta))`` are the track frame's, and the
creepages are the slip of the wheel against the rail in these directions. On the wheel, a body of
revolution, the normal passes through the axle: the forces act at the contact point's lead
``x = -psi (p_y - side r tan(delta))`` (:func:`rackfem.simulation.kernels.contact_lead_x`), where the normal force
has no moment about the axle and the creep forces' moment about it is the one their creepages' spin
terms imply (docs/model.md, "Wheel-rail contact"). In a curve the wheelset's x force also carries
``kappa' T_z`` (the contact yaw moment at the track's yaw rate, docs/model.md "Curves").
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from rackfem.excitation.builder import SMOOTH
from rackfem.scenario import apply_overrides, default_scenario
from rackfem.simulation.system import build_system, static_wheel_load_n
from rackfem.vehicle.builder import VehicleModel, rotation_matrices

SPEED_M_S = 30.0 / 3.6
YAW_RAD = -0.020         # the tightest curve's leading wheelset (docs/model.md, "Tightest curve")
LATERAL_M = -0.0094      # towards the right rail: its flange in contact (clearance 9 mm); adjusted below
FLANGE_GAP_M = -7e-5     # the flange's overlap: a flange normal force of about 40 kN
RADIUS_M = 120.0


def _yawed_state(radius_m: float | None, contact: dict | None = None):
    """Wheelset 1 of a system at 30 km/h, pressed onto its rails by the static load, displaced towards the
    right rail into flange contact and yawed by YAW_RAD, rolling with a small longitudinal creepage."""
    over = {"irregularity": SMOOTH, "contact": contact or {}}
    if radius_m is not None:
        over["track"] = {"alignment": [{"type": "curve", "length_m": 3000.0, "radius_m": radius_m}]}
    sc = apply_overrides(default_scenario(), over, "test")
    system = build_system(sc, SPEED_M_S)
    system.start_running(SPEED_M_S, 0.0)
    c = system.coupling
    q = np.array(system.mbs.systemData.GetODE2Coordinates())
    qd = np.array(system.mbs.systemData.GetODE2Coordinates_t())
    i0 = int(system.vehicle.ode2_index[VehicleModel.WS1])
    c.evaluate(q, qd, 0.0)
    q[i0 + 2] += float(c.wheel_rail.static_vertical_gap_m(static_wheel_load_n(sc))) + c._buf["w9"][:2].mean()
    c.evaluate(q, qd, 0.0)
    tread_gap = float(c._wr_out.normal_gap_m[0, 0])        # the static load's gap of a centred wheel
    q[i0 + 1] += LATERAL_M
    q[i0 + 5] = YAW_RAD                                    # rotation vector about z: the axle yawed by psi
    qd[i0] = SPEED_M_S
    qd[i0 + 4] = SPEED_M_S / sc.contact.wheel_radius_m * (1.0 + 2e-4)  # body-frame spin about the axle
    # height, roll and lateral position: both treads at the static gap, the right flange FLANGE_GAP_M in contact
    arm = float(c.wheel_lat[0])
    sin_f = math.sin(math.radians(sc.contact.flange_angle_deg))
    for _ in range(8):
        c.evaluate(q, qd, 0.0)
        g = np.array(c._wr_out.normal_gap_m)[:, :2]
        e_left, e_right = g[0, 0] - tread_gap, g[0, 1] - tread_gap
        q[i0 + 2] -= 0.5 * (e_left + e_right)
        q[i0 + 3] -= 0.5 * (e_left - e_right) / arm
        q[i0 + 1] -= (g[1, 1] - e_right - FLANGE_GAP_M) / sin_f
    return sc, system, c, q, qd, i0


@pytest.mark.parametrize("radius_m", [None, RADIUS_M], ids=["straight", "curve"])
def test_yawed_wheelset_forces_against_a_hand_calculation(radius_m):
    """Wheelset 1 yawed by -20 mrad with its right flange in contact, both paths.

    (a) The numba kernels equal the numpy reference (1e-12 of the largest force: round-off).
    (b) The moment about the axle (the body-frame y torque) is that of the creep forces alone,
        ``-sum r_p (F_x + psi F_y / cos(delta_p))`` (the hand calculation, small angles: the spin terms of
        the creepages ``-Omega r_p`` and ``-Omega r_p psi / cos(delta)``), within 3e-3 relative (measured 9e-4:
        the hand formula leaves out the roll's ``phi T_z``, 1.4e-3 here, and terms of order psi^2 = 4e-4). The flange's normal force, applied in the axle plane, had the moment
        ``psi r N sin(delta)`` (313 N m here, against the creep forces' 1.8 kN m): that is asserted absent.
    (c) The yaw moment about the wheelset centre uses the flange lead ``side psi r tan(delta)`` (21 mm):
        ``T_z = sum (x_p F_y,track - p_y F_x)`` with ``x_p = -psi (p_y - side r_p tan(delta_p))``, within 5e-3
        relative: the hand formula leaves out the wheelset's roll phi (0.9 mrad here), which changes the
        flange's lead by ``tan(delta) phi`` = 2.4e-3 relative (measured 1.2e-3 on T_z).
    (d) The x force is the sum of the creep forces, plus ``kappa' T_z`` in the curve (``kappa' = cos(theta)^2 / R``
        without cant: the track's yaw rate per unit speed on the default 120 per mille), to 1e-9 of the largest force.
    (e) Work consistency: the power of the generalized forces on the wheelset's velocities (``F_x V + T_y Omega``;
        the gap rate is zero in this state) is minus the creep law's dissipation ``-sum V (F_x xi_x + F_y xi_y)``
        (the laws have no spin moment), within 3e-3 relative (measured 1.2e-3): the creepages use the profile's
        rolling radius ``r_0 + lambda y``, the moments the contact point's height below the wheelset centre,
        which differ by up to 0.8 mm of 380 mm here (the wheel's roll and conical offset), besides the
        creepages' linearisation in psi (psi^2 / 2 = 2e-4). Applied in the axle plane (as before the lead was
        introduced) the same forces had the power +1.1 kW against the law's -10.2 kW: the flange's normal
        force had the moment ``psi r N sin(delta)`` about the axle (313 N m, 6.9 kW at Omega = 22 rad/s) and its
        lateral creep force worked on ``cos(delta) s_y`` instead of ``s_y / cos(delta)``.
    """
    sc, system, c, q, qd, i0 = _yawed_state(radius_m)
    fv, ft = (a.copy() for a in c.evaluate(q, qd, 0.0))
    out = c._wr_out
    N = np.array(out.normal_force_n)[:, :2]
    assert N[1, 1] > 10e3 and N[1, 0] == 0.0, N          # right wheel (1): flange in contact; left: tread only
    fv_ref, ft_ref = c.evaluate_reference(q, qd, 0.0)
    scale = np.abs(fv_ref).max()
    np.testing.assert_allclose(fv, fv_ref, rtol=0, atol=1e-12 * scale)
    np.testing.assert_allclose(ft, ft_ref, rtol=0, atol=1e-12 * np.abs(ft_ref).max())

    fx = np.array(out.creep_force_long_n)[:, :2]
    fy = np.array(out.creep_force_lat_n)[:, :2]
    fyt = np.array(out.force_y_n)[:, :2]
    delta = np.array(out.contact_angle_rad)[:, :2]
    side = np.array([1.0, -1.0])[None, :]
    # contact point relative to the wheelset centre: lateral p_y and height p_z (= -r_p) as the coupling has them
    y0, z0 = c.ref_pos[VehicleModel.WS1, 1] + q[i0 + 1], c.ref_pos[VehicleModel.WS1, 2] + q[i0 + 2]
    py = (c.rail_lat[:2] + c._buf["vl8"][:2] - y0)[None, :] + np.array(out.contact_lateral_m)[:, :2]
    pz = (c._buf["w9"][:2] - z0)[None, :] - np.broadcast_to(out.contact_depth_m, (2, c.n_wheels))[:, :2]
    r_p = -pz
    R = rotation_matrices(q[i0 + 3:i0 + 6][None, :])[0]
    psi = math.atan2(-R[0, 1], R[1, 1])
    assert psi == pytest.approx(YAW_RAD, abs=1e-6)  # the rotation vector also holds the roll (0.9 mrad)

    t_body = fv.reshape(-1, 6)[VehicleModel.WS1, 3:6]
    axle_hand = float(-(r_p * (fx + psi * fy / np.cos(delta))).sum())
    assert t_body[1] == pytest.approx(axle_hand, rel=3e-3)
    normal_moment = abs(psi) * float((r_p * N * np.sin(delta))[1, 1])
    assert normal_moment > 0.05 * abs(axle_hand) and abs(t_body[1] - axle_hand) < 0.01 * normal_moment

    x_lead = -psi * (py - side * r_p * np.tan(delta))
    assert x_lead[1, 1] - (-psi * py[1, 1]) == pytest.approx(-psi * 0.39 * math.tan(math.radians(70.0)), rel=0.05)  # 21 mm
    tz_hand = float((x_lead * fyt - py * fx).sum())
    t_global = R @ t_body
    assert t_global[2] == pytest.approx(tz_hand, rel=5e-3)

    kappa = 0.0 if radius_m is None else math.cos(sc.track.gradient_rad) ** 2 / radius_m
    fx_ws = fv.reshape(-1, 6)[VehicleModel.WS1, 0]
    assert fx_ws == pytest.approx(float(fx.sum()) + kappa * t_global[2], abs=1e-9 * scale)
    if radius_m is not None:
        assert abs(kappa * t_global[2]) > 1.0  # the curve term is there (tens of N)

    V = c._kin[6, :2]
    dissipated = -float(((fx * np.array(out.creepage_long)[:, :2] + fy * np.array(out.creepage_lat)[:, :2]) * V).sum())
    assert dissipated > 0.0
    power = fx_ws * qd[i0] + t_body[1] * qd[i0 + 4]
    assert power == pytest.approx(-dissipated, rel=3e-3)


def test_yawed_wheelset_on_table_profiles_kernels_equal_reference():
    """The S1002 wheel on the 54E1-like rail (a contact table: the contact angles change per step and point):
    wheelset 1 yawed and displaced towards the right rail as above, in the curve; the numba kernels equal the
    numpy reference to 1e-12 of the largest force, and the normal forces have no moment about the axle:
    with the creep forces all but off (mu = 1e-6: they are at most ``mu N``) the axle moment is below 1e-4 of
    ``r N psi``, the normal forces' moment in the axle plane (the creep forces' share is about 5e-5 of it)."""
    for mu in (0.3, 1e-6):
        sc, system, c, q, qd, i0 = _yawed_state(RADIUS_M, {"profile": "s1002", "friction_coefficient": mu})
        fv, ft = (a.copy() for a in c.evaluate(q, qd, 0.0))
        N = np.array(c._wr_out.normal_force_n)[:, :2]
        assert N.sum() > 50e3
        fv_ref, ft_ref = c.evaluate_reference(q, qd, 0.0)
        np.testing.assert_allclose(fv, fv_ref, rtol=0, atol=1e-12 * np.abs(fv_ref).max())
        np.testing.assert_allclose(ft, ft_ref, rtol=0, atol=1e-12 * np.abs(ft_ref).max())
        if mu < 1e-3:
            axle_moment = fv.reshape(-1, 6)[VehicleModel.WS1, 4]
            assert abs(axle_moment) < 1e-4 * 0.39 * N.sum() * abs(YAW_RAD), axle_moment


def test_power_balance_in_the_tightest_steady_curve(monkeypatch):
    """The traction pays for what the contacts dissipate: scenarios/tightest_curve.toml (R = 120 m, cant 25 mm,
    120 per mille, 30 km/h; the leading wheelset against its flange at an angle of attack of -20 mrad).

    Over the record (0.6 s after a 0.3 s run-in: one period of the car's 1.7 Hz longitudinal swing), the
    contacts' resistance by Newton, ``F_mesh - M g sin(theta) - R(v) - sum m_i dv_i / dt`` (the mean force
    along the track beyond the gradient, the running resistance and the bodies' momentum change), times the
    speed equals the power the creep law dissipates, ``-sum V (F_x xi_x + F_y xi_y)`` at every contact (no spin
    moment in the laws), plus the power the contact forces put into the track, ``-sum F . v_rail``. Tolerance 4 %
    of the dissipation (measured 1.6 %): the record's mean holds the decaying start transient (its momentum is
    corrected, the spring energy and the suspension and Hunt-Crossley dampers' dissipation of the swing are
    not) and the contact geometry's 2e-3 difference of lever and rolling radius (test above). With the forces in
    the axle plane and without ``kappa' T_z`` the traction paid nothing (-20 W against 17.9 kW dissipated)."""
    from rackfem.scenario import load_scenario
    from rackfem.simulation import coupling as coupling_module
    from rackfem.simulation.run import run_two_stage
    from rackfem.vehicle.builder import GRAVITY_M_PER_S2
    from rackfem.vehicle.topology import VehicleTopology
    from tests.conftest import SCENARIOS_DIR

    rows = []
    evaluate = coupling_module.TrainTrackCoupling.evaluate

    def recording(self, q, qd, t):
        f_v, f_t = evaluate(self, q, qd, t)
        out = self._wr_out
        v = self._kin[6]
        dissipated = -float(((np.asarray(out.creep_force_long_n) * np.asarray(out.creepage_long)
                              + np.asarray(out.creep_force_lat_n) * np.asarray(out.creepage_lat)) * v[None, :]).sum())
        fw = self._buf["Fw"]
        to_track = -float((fw[:, 1] * self.rail_vy_raw + fw[:, 2] * self._buf["wd9"][:self.n_wheels]).sum())
        rows.append((t, dissipated, to_track, float(self.state.pinion_mesh_fx_n.sum()), self.state.resistance_n,
                     *qd[self.vidx[:, 0]]))
        return f_v, f_t

    monkeypatch.setattr(coupling_module.TrainTrackCoupling, "evaluate", recording)
    sc = apply_overrides(load_scenario(SCENARIOS_DIR / "tightest_curve.toml"), {"solver": {"run_in_s": 0.3, "run_in_max_s": 0.3}},
                         "test")
    duration = 0.6
    run_two_stage(sc, 30.0 / 3.6, duration)
    a = np.array(rows)
    w = a[a[:, 0] >= a[-1, 0] - duration]
    m = np.array([b.mass_kg for b in VehicleTopology.from_scenario(sc).bodies])
    vel = w[:, 5:]
    inertia = float(m @ (vel[-1] - vel[0])) / (w[-1, 0] - w[0, 0])
    gradient = m.sum() * GRAVITY_M_PER_S2 * math.sin(sc.track.gradient_rad)
    resistance = w[:, 3].mean() - gradient - w[:, 4].mean() - inertia
    speed = float((vel @ m).mean() / m.sum())
    dissipated, to_track = w[:, 1].mean(), w[:, 2].mean()
    assert dissipated > 10e3                                   # 17.7 kW: the flange contact in the curve
    assert resistance * speed == pytest.approx(dissipated + to_track, rel=0.04)
