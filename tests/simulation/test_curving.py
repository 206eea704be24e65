"""Steady curving in track-following coordinates (rackfem.simulation.alignment_loads, docs/model.md "Curves").

Known answers: the per-body curve loads against the vector balance of
:func:`rackfem.track.alignment.steady_curving_track_forces_n`; a straight plan adds nothing (bit-identical);
a plan that changes under the run is refused; and (slow) the quasi-static curving of the whole car
against an independent linear curving calculation (Boocock 1969; Iwnicki (ed.), Handbook of Railway
Vehicle Dynamics, 2006, ch. "Curving"), the car-body lateral acceleration against ``a_q = v^2 / R - g h / s_0``.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.optimize import root

from rackfem.errors import ScenarioError
from rackfem.excitation.builder import SMOOTH
from rackfem.scenario import apply_overrides, default_scenario
from rackfem.simulation.alignment_loads import profile_loads_for
from rackfem.track.alignment import steady_curving_track_forces_n
from rackfem.vehicle.builder import GRAVITY_M_PER_S2 as G
from rackfem.vehicle.topology import VehicleTopology

SHORT = {"solver": {"equilibrium_duration_s": 0.3, "run_in_s": 0.1}, "irregularity": SMOOTH}


def curve_scenario(radius_m: float, cant_m: float = 0.0, gradient_permille: float = 0.0, **over):
    rows = [{"type": "curve", "length_m": 3000.0, "radius_m": radius_m, "cant_m": cant_m}]
    o = {**SHORT, **over, "track": {"gradient_permille": gradient_permille, "alignment": rows, **over.get("track", {})}}
    return apply_overrides(default_scenario(), o, "test")


def test_curve_loads_follow_the_vector_balance():
    """The per-body loads (beside the built gravity) give, with it, the force the rails must supply on a
    steadily curving body (steady_curving_track_forces_n): lateral and normal to 1e-9 relative (the
    tables are exact on a constant gradient), on 120 per mille with cant, both curve directions."""
    for radius, cant in ((150.0, 0.05), (-150.0, -0.05)):  # the cant is given >= 0 and signed with the curve
        sc = curve_scenario(radius, abs(cant), gradient_permille=120.0)
        topo = VehicleTopology.from_scenario(sc)
        loads = profile_loads_for(sc, topo, 100.0)
        assert loads is not None and loads.curved
        x = topo.positions_m()[:, 0]
        m = np.array([b.mass_kg for b in topo.bodies])
        v = np.full(len(m), 8.0)
        fx, fy, fz = loads.curve_loads(x, v)
        th = sc.track.gradient_rad
        y_ref, n_ref = steady_curving_track_forces_n(m, 8.0, radius, cant, sc.track.rail_centre_distance_m, th, G)
        # the applied load (gravity + inertial) is minus the rails' force; the built gravity carries -m g cos(theta) in z
        assert fy == pytest.approx(-y_ref, rel=1e-9)
        assert fz - m * G * math.cos(th) == pytest.approx(-n_ref, rel=1e-9)
        assert np.abs(fx).max() < 1e-9 * m.max()


def test_straight_plan_adds_nothing_and_a_transition_builds_chainage_dependent_loads():
    """No plan and a straight plan give no loads (the default run is untouched); a transition or a curve
    entry under the run builds loads that follow each body's chainage (``varying``)."""
    sc = apply_overrides(default_scenario(), {"track": {"alignment": [{"type": "straight", "length_m": 500.0}]}}, "t")
    assert profile_loads_for(sc, VehicleTopology.from_scenario(sc), 100.0) is None
    rows = [{"type": "straight", "length_m": 30.0}, {"type": "transition", "length_m": 20.0},
            {"type": "curve", "length_m": 500.0, "radius_m": 300.0, "cant_m": 0.05}]
    sc = apply_overrides(default_scenario(), {"track": {"alignment": rows, "gradient_permille": 0.0}}, "t")
    loads = profile_loads_for(sc, VehicleTopology.from_scenario(sc), 100.0)
    assert loads is not None and loads.curved and loads.varying
    steady = profile_loads_for(curve_scenario(300.0, 0.05), VehicleTopology.from_scenario(curve_scenario(300.0, 0.05)), 100.0)
    assert steady.curved and not steady.varying


# ------------------------------------------------------------------ transitions (docs/model.md, "Curve transitions")
TRANSITION = [{"type": "straight", "length_m": 30.0}, {"type": "transition", "length_m": 40.0},
              {"type": "curve", "length_m": 2000.0, "radius_m": 300.0, "cant_m": 0.05}]


def transition_scenario(rows=TRANSITION, **over):
    o = {**SHORT, "solver": {**SHORT["solver"], "run_in_max_s": 0.1}, **over,
         "track": {"gradient_permille": 0.0, "alignment": rows, **over.get("track", {})}}
    return apply_overrides(default_scenario(), o, "test")


def test_transition_loads_follow_each_body_chainage():
    """Along a clothoid with a linear cant ramp every body carries the steady-curve load of the curvature and cant at
    its own chainage: against steady_curving_track_forces_n with the local radius and cant, 1e-9 relative (the plan
    tables interpolate linearly between 1 cm steps, on which curvature and cant are exactly linear)."""
    sc = transition_scenario()
    topo = VehicleTopology.from_scenario(sc)
    loads = profile_loads_for(sc, topo, 200.0)
    from rackfem.track.alignment import alignment_from_scenario

    al = alignment_from_scenario(sc)
    m = np.array([b.mass_kg for b in topo.bodies])
    for shift in (0.0, 20.0, 45.0, 70.0):  # straight, entering, inside the transition, the rear in it and the front in the curve
        x = topo.positions_m()[:, 0] + shift
        s = loads.chainage_m(x)
        fx, fy, fz = loads.curve_loads(x, np.full(len(m), 8.0))
        k = al.curvature_per_m(s)
        radius = np.where(k != 0.0, 1.0 / np.where(k != 0.0, k, 1.0), np.inf)
        y_ref, n_ref = steady_curving_track_forces_n(m, 8.0, radius, al.cant_m(s), sc.track.rail_centre_distance_m, 0.0, G)
        np.testing.assert_allclose(fy, -y_ref, rtol=1e-9, atol=1e-9 * m.max())
        np.testing.assert_allclose(fz - m * G, -n_ref, rtol=1e-9)


def test_transition_suspension_geometry_against_the_clothoid_series():
    """The relative geometry of the suspensions' offsets (ProfileLoads.relative_geometry, from the clothoid's exact
    plan positions) against the independent small-angle series of a clothoid kappa(s) = kappa_U + c u: a track point
    u ahead of the upper body's chainage lies at y = kappa_U u^2 / 2 + c u^3 / 6 in its tangent frame, yawed by
    kappa_U u + c u^2 / 2, rolled by -(phi(s_U + u) - phi(s_U)) (the cant ramp, linear). Tolerances: the series'
    neglected terms, of relative order (kappa u)^2 < 1e-3 at u = 7 m, R = 300 m; 1e-12 rad for the roll.
    On the steady curve beyond the transition the offsets are set_suspension_offsets' steady small-angle ones to 1e-4
    relative (the exact circle's versine R (1 - cos(a / R)) against kappa a^2 / 2 differs by (kappa a)^2 / 12, 4.5e-5
    over the 7 m from the car body to a bogie at R = 300 m)."""
    sc = transition_scenario()
    topo = VehicleTopology.from_scenario(sc)
    loads = profile_loads_for(sc, topo, 200.0)
    c = (1.0 / 300.0) / 40.0
    dphi = math.asin(0.05 / sc.track.rail_centre_distance_m) / 40.0  # the cant ramp is linear in h: asin nearly linear
    for s_u, u in ((35.0, 7.0), (50.0, -7.0), (45.0, 1.2), (40.0, -1.2)):
        y, alpha, rho = loads.relative_geometry(np.array([s_u + u]), np.array([s_u]))
        k_u = c * (s_u - 30.0)
        y_ref = k_u * u * u / 2 + c * u ** 3 / 6
        a_ref = k_u * u + c * u * u / 2
        assert float(y[0]) == pytest.approx(y_ref, rel=1e-3, abs=1e-9)
        assert float(alpha[0]) == pytest.approx(a_ref, rel=1e-3, abs=1e-12)
        phi = [math.asin(0.05 * (s - 30.0) / 40.0 / sc.track.rail_centre_distance_m) for s in (s_u, s_u + u)]
        assert float(rho[0]) == pytest.approx(-(phi[1] - phi[0]), abs=1e-9)
        assert abs(float(rho[0])) == pytest.approx(dphi * abs(u), rel=1e-3)

    from rackfem.vehicle.layout import VehicleLayout

    layout = VehicleLayout.from_scenario(sc)
    ref = topo.positions_m()

    class _V:  # the connectors' bookkeeping without a model: the offsets start at zero
        pass

    vehicle = _V()
    vehicle.topology, vehicle.layout = topo, layout
    vehicle.primary_connectors = list(range(len(topo.links_of("primary"))))
    vehicle.secondary_connectors = list(range(100, 100 + len(topo.links_of("secondary"))))

    class _M:
        def GetObjectParameter(self, conn, name):
            return [0.0, 0.0, 0.0]

        def SetObjectParameter(self, conn, name, value):
            pass

    vehicle.ode2_index = np.zeros(len(topo.bodies), dtype=np.int64)
    loads._collect_connectors(_M(), vehicle)
    x = ref[:, 0] + 100.0  # the whole car on the steady curve (it starts at 70 m)
    delta = loads.suspension_deltas(x)
    k = 1.0 / 300.0
    expect = []
    for kind, points in (("primary", layout.primary_points), ("secondary", layout.secondary_points)):
        for i, link in enumerate(topo.links_of(kind)):
            a = ref[link.lower, 0] - ref[link.upper, 0]
            d = np.asarray(points[link.number - 1 if kind == "primary" else i]) - ref[link.lower]
            expect.append([-k * a * d[1], 0.5 * k * a * a + k * a * d[0], 0.0])
    np.testing.assert_allclose(delta, np.array(expect), rtol=1e-4, atol=1e-12)


# ------------------------------------------------------------------ independent quasi-static curving solver
def linear_curving(sc, speed_m_per_s: float, kappa_at=None, travel_m: float = 0.0) -> dict[str, np.ndarray]:
    """Quasi-static equilibrium of the car (car body, bogies, wheelsets; pinions on the bogies: their mass
    on their bogie) in a steady curve, by the classic linear theory:

    * each body ``i`` has the longitudinal, lateral and yaw coordinates ``(x_i, y_i, psi_i)`` relative to the
      track at its own chainage (the car body's ``x`` fixed: the drive);
    * a suspension spring between the points of a lower body ``L`` and an upper body ``U`` (the upper body's
      frame is the tangent at its centre, where a track-following lower body at ``a`` ahead sits at the
      versine ``kappa a^2 / 2`` yawed by ``kappa a``) deflects by the difference of the two points' real
      positions, its force is ``k`` times that (per axis, the scenario's stiffnesses);
    * each wheel (side ``s``, contact arm ``b``) carries the linear creep forces ``F_x = f11 s (lambda y / r0 +
      b kappa)`` (the rolling-radius difference against the path-length difference of the rails) and
      ``F_y = f22 psi`` (the angle of attack), ``f11``, ``f22`` the creep law's slopes at the static wheel load;
    * the bodies carry ``m (g sin(phi) - v^2 kappa cos(phi))`` laterally; no flange contact, no spin
      creep (its lateral forces cancel between the two wheels of an evenly loaded wheelset), no gravitational
      stiffness (a cone of constant angle has none).

    Solved with scipy.optimize.root (the equations are linear: one Newton step, checked converged).

    ``kappa_at``: a plan curvature that changes along the track (a callable of the chainage, level track without
    cant), the car ``travel_m`` ahead of its start: each body carries the load of the curvature at its own
    chainage, each wheelset its own ``b kappa``, and a lower body ``a`` ahead of an upper one sits at
    ``y = int_0^a (a - u) kappa(s_U + u) du`` yawed by ``int_0^a kappa(s_U + u) du`` (scipy.integrate.quad: the
    small-angle geometry of any plan, independent of the clothoid formulas).
    """
    from scipy.integrate import quad

    from rackfem.contact.force_law import WheelRailContact
    from rackfem.simulation.system import static_wheel_load_n
    from rackfem.vehicle.layout import VehicleLayout

    topo = VehicleTopology.from_scenario(sc)
    layout = VehicleLayout.from_scenario(sc)
    ref = topo.positions_m()
    v = sc.vehicle
    nb = len(topo.bodies)
    kinds = [b.kind for b in topo.bodies]
    mass = np.array([b.mass_kg for b in topo.bodies])
    lumped = mass.copy()
    for p in topo.pinions:  # the pinion rides on its bogie (rigid joint): its mass adds there
        lumped[p.bogie] += lumped[p.body]
        lumped[p.body] = 0.0
    if kappa_at is None:
        kappa = 1.0 / sc.track.alignment[0]["radius_m"]
        sin_phi = math.copysign(sc.track.alignment[0].get("cant_m", 0.0), kappa) / sc.track.rail_centre_distance_m
        kappa_at = lambda s: kappa  # noqa: E731 - one steady curve
    else:
        kappa, sin_phi = math.nan, 0.0
    cos_phi = math.sqrt(1.0 - sin_phi * sin_phi)
    x_abs = ref[:, 0] + travel_m
    kappa_body = np.array([kappa_at(x) for x in x_abs])
    lat_load = lumped * (G * sin_phi - speed_m_per_s ** 2 * kappa_body * cos_phi)

    def track_seen_from(up: int, a: float) -> tuple[float, float]:
        """Lateral position and yaw of the track a ahead of body ``up``, in its tangent frame."""
        if not np.isnan(kappa):
            return 0.5 * kappa * a * a, kappa * a
        y = quad(lambda u: (a - u) * kappa_at(x_abs[up] + u), 0.0, a, points=None, epsabs=1e-15, limit=200)[0]
        yaw = quad(lambda u: kappa_at(x_abs[up] + u), 0.0, a, epsabs=1e-15, limit=200)[0]
        return y, yaw

    geometry = {}

    contact = WheelRailContact.from_parameters(sc.contact, rail_half_distance_m=layout.rail_crown_lateral_m, time_step_s=0.0,
                                               gauge_m=sc.track.gauge_m, static_wheel_load_n=static_wheel_load_n(sc))
    b_arm = abs(float(contact._side_lever[0, 0]))
    lam = abs(float(contact._side_slope[0, 0]))
    r0 = float(contact._r0[0, 0])
    # the creep coefficients: the slopes of the contact's creep law at the static wheel load, at zero
    # longitudinal and lateral creepage with the spin of the conical tread (central differences of
    # WheelRailContact.evaluate, the same law and coefficients the simulation uses): Kalker's f_ii = G a b c_ii
    # reduced by the spin's share of the saturation (about 40 % for conicity 0.2: its spin 0.5 1/m)
    q_wheel = mass.sum() * G * cos_phi / (2 * len(topo.wheelset_rows))
    dz = contact.static_vertical_gap_m(np.full(contact.n_wheels, q_wheel))
    vel = max(speed_m_per_s, 1.0)

    def forces(yaw, yaw_rate):
        f = contact.evaluate(dz, 0.0, 0.0, 0.0, yaw, yaw_rate, vel, vel / r0)
        return float(np.asarray(f.force_x_n).ravel()[0]), float(np.asarray(f.total_force_y_n).ravel()[0])

    e = 1e-6
    f11 = (forces(0.0, e * vel / b_arm)[0] - forces(0.0, -e * vel / b_arm)[0]) / (2 * e)
    f22 = (forces(e, 0.0)[1] - forces(-e, 0.0)[1]) / (2 * e)

    kp = np.array([v.primary_longitudinal_stiffness_n_per_m, v.primary_lateral_stiffness_n_per_m])
    ks = np.array([v.secondary_longitudinal_stiffness_n_per_m, v.secondary_lateral_stiffness_n_per_m])
    springs = [(link.lower, link.upper, layout.primary_points[link.number - 1], kp) for link in topo.links_of("primary")]
    springs += [(link.lower, link.upper, layout.secondary_points[i], ks) for i, link in enumerate(topo.links_of("secondary"))]
    springs += [(link.lower, link.upper, np.array([ref[link.lower, 0], 0.0, 0.0]), np.array([v.traction_rod_stiffness_n_per_m, 0.0]))
                for link in topo.links_of("traction_rod")]
    free = [i for i in range(nb) if kinds[i] != "pinion"]
    cb = topo.carbody_row

    def unpack(u):
        X = np.zeros((nb, 3))
        j = 0
        for i in free:
            if i == cb:
                X[i, 1:] = u[j:j + 2]
                j += 2
            else:
                X[i] = u[j:j + 3]
                j += 3
        for p in topo.pinions:
            X[p.body] = X[p.bogie]
        return X

    def residual(u):
        X = unpack(u)
        F = np.zeros((nb, 3))
        F[:, 1] += lat_load
        for lo, up, point, k in springs:
            a = ref[lo, 0] - ref[up, 0]
            dl = point[:2] - ref[lo, :2]
            du = point[:2] - ref[up, :2]
            # real positions in the upper body's frame: its point, and the lower body's point on the curve
            pu = du + X[up, :2] + X[up, 2] * np.array([-du[1], du[0]])
            if (lo, up) not in geometry:
                geometry[(lo, up)] = track_seen_from(up, a)
            y_track, yaw_track = geometry[(lo, up)]
            alpha = yaw_track + X[lo, 2]
            pl = np.array([a, y_track]) - ref[up, :2] + ref[lo, :2] - np.array([a, 0.0]) \
                + X[lo, :2] + dl + alpha * np.array([-dl[1], dl[0]])
            f = k * (pu - pl)        # on the lower body (+), the upper (-)
            F[lo, :2] += f
            F[lo, 2] += dl[0] * f[1] - dl[1] * f[0]
            F[up, :2] -= f
            F[up, 2] -= du[0] * f[1] - du[1] * f[0]
        for w in topo.wheelset_rows:
            y, psi = X[w, 1], X[w, 2]
            for s in (1.0, -1.0):
                fx = f11 * s * (lam * y / r0 + b_arm * kappa_body[w])
                F[w, 0] += fx
                F[w, 1] += f22 * psi
                F[w, 2] += -s * b_arm * fx
        for p in topo.pinions:
            F[p.bogie] += F[p.body]
        out = []
        for i in free:
            out.extend(F[i, 1:] if i == cb else F[i])
        return np.array(out)

    n_u = 3 * len(free) - 1
    sol = root(residual, np.zeros(n_u), method="hybr", options={"xtol": 1e-14})
    assert np.abs(residual(sol.x)).max() < 1e-6 * mass.sum() * G, (sol.message, np.abs(residual(sol.x)).max())
    X = unpack(sol.x)
    ws = topo.wheelset_rows
    return {"lateral_m": X[ws, 1], "yaw_rad": X[ws, 2], "free_rolling_m": -r0 * b_arm * kappa / lam,
            "f11": f11, "f22": f22}


@pytest.mark.slow
def test_quasi_static_curving_against_linear_theory_and_the_lateral_acceleration():
    """The case: R = 8000 m, no cant, 8 m/s on the level, smooth track, conicity 0.1 (a moderately worn
    conical profile; the default 0.05 doubles the kinematic wavelength, 31 m, and the settling time).
    Why so wide a curve: the bogies are stiff in yaw (primary longitudinal 10.1 MN/m at +-0.75 m), so the
    wheelsets shift outward by about 1 + f22 a^2 / (f11 b^2) = 6 times the free-rolling offset
    r0 b kappa / lambda; at R = 1500 m with conicity 0.05 the linear theory puts the leading wheelset at
    16 mm, beyond the 9 mm flange clearance, and at R = 1200 m with conicity 0.2 the creepages (2e-3)
    saturate the creep law (30 % of mu N). At R = 8000 m the largest lateral displacement is 1.6 mm and
    the creepages stay below 2e-4, where the creep law is linear to about 1 %.

    (b) The simulation's wheelset lateral displacements and yaw angles (mean over the last 0.3 s of 6 s,
    the slowest lateral mode decayed to < 3 % of the values) agree with the independent linear solution
    (:func:`linear_curving`) within 10 % of its largest value (the lateral displacements) and 15 % (the
    yaw angles: they are differences of small numbers, 0.1 mrad, and include the rail's lateral
    deflection under the wheels, which the linear theory's rigid rails leave out).
    (c) The car-body lateral acceleration (mean over the last 2 s) is a_q = v^2 / R within 2 % (its
    oscillation about the mean), and the sum of the lateral wheel forces is the rails' force
    M a_q of steady_curving_track_forces_n within 5 % (plus 20 N: the residual lateral dynamics)."""
    from rackfem.simulation.run import run_two_stage
    from rackfem.track.alignment import uncompensated_lateral_acceleration_m_per_s2

    v = 8.0
    sc = curve_scenario(8000.0, contact={"conicity": 0.1})
    ref = linear_curving(sc, v)
    assert np.abs(ref["lateral_m"]).max() < 0.5 * sc.contact.flange_clearance_m
    r = run_two_stage(sc, v, 6.0)
    t = np.asarray(r.time)
    late = t > t[-1] - 0.3
    sig = r.signals
    y = np.array([np.asarray(sig[f"wheelset_{n}_lateral_displacement"])[late].mean() for n in range(1, 5)])
    psi = np.array([np.asarray(sig[f"wheelset_{n}_yaw"])[late].mean() for n in range(1, 5)])
    np.testing.assert_allclose(y, ref["lateral_m"], atol=0.10 * np.abs(ref["lateral_m"]).max())
    np.testing.assert_allclose(psi, ref["yaw_rad"], atol=0.15 * np.abs(ref["yaw_rad"]).max())

    last2 = t > t[-1] - 2.0
    a_q = float(uncompensated_lateral_acceleration_m_per_s2(v, 8000.0, 0.0, sc.track.rail_centre_distance_m, gravity_m_per_s2=G))
    assert np.asarray(sig["carbody_acc_y"])[last2].mean() == pytest.approx(a_q, rel=0.02)
    topo = VehicleTopology.from_scenario(sc)
    y_rails, _ = steady_curving_track_forces_n(sum(b.mass_kg for b in topo.bodies), v, 8000.0, 0.0,
                                               sc.track.rail_centre_distance_m, 0.0, G)
    lateral = sum(np.asarray(sig[f"wheel_{k}_lateral_force"])[last2].mean() for k in range(1, 9))
    assert lateral == pytest.approx(float(y_rails), rel=0.05, abs=20.0)


@pytest.mark.slow
def test_tight_curve_flanges_the_leading_outer_wheel():
    """(d) Qualitative: R = 150 m, no cant, 5 m/s, the default wheels (conicity 0.05). The linear theory's
    outward shift of the leading wheelset (about 6 r0 b kappa / lambda = 150 mm) is far beyond the flange
    clearance, so the leading wheelset (1) must run against the outer (right) rail: displaced outward by
    at least the flange clearance less 1 mm, its outer wheel (wheel 2) carrying the largest lateral force
    of all wheels, directed to the curve centre (+y), with Y/Q above 0.3 (a flange force, not a tread
    creep force: tread creep alone is bounded by mu = 0.3) and below Nadal's limit of the 70 deg flange.
    Mean over the last 0.5 s of 2 s (the flange contact settles within 0.5 s)."""
    from rackfem.analysis.rack_safety import nadal_limit
    from rackfem.simulation.run import run_two_stage

    sc = curve_scenario(150.0)
    r = run_two_stage(sc, 5.0, 2.0)
    t = np.asarray(r.time)
    late = t > t[-1] - 0.5
    sig = r.signals
    y1 = np.asarray(sig["wheelset_1_lateral_displacement"])[late].mean()
    assert y1 < -(sc.contact.flange_clearance_m - 0.001)
    lat = np.array([np.asarray(sig[f"wheel_{k}_lateral_force"])[late].mean() for k in range(1, 9)])
    q = np.array([np.asarray(sig[f"wheel_{k}_normal_force"])[late].mean() for k in range(1, 9)])
    assert lat[1] > 0.0 and np.argmax(np.abs(lat)) == 1
    y_over_q = lat[1] / q[1]
    limit = nadal_limit(math.radians(sc.contact.flange_angle_deg), sc.contact.friction_coefficient)
    assert 0.3 < y_over_q < limit, (y_over_q, limit)


def test_curving_kinematics_yaw_rate_and_gauge_widening():
    """add_curving_kinematics on a contact kinematics array: a wheelset without yaw rate of its own (the
    coupling has removed the spin's part along the rolled axle) gets exactly the track's yaw rate v kappa
    on the level without cant, and a gauge widening w moves each wheel's displacement relative to its
    rail by -side w / 2 (exact)."""
    sc = curve_scenario(300.0, track={"alignment": [{"type": "curve", "length_m": 3000.0, "radius_m": 300.0,
                                                     "gauge_widening_m": 0.01}]})
    topo = VehicleTopology.from_scenario(sc)
    loads = profile_loads_for(sc, topo, 100.0)
    v, spin = 8.0, 8.0 / 0.38
    kin = np.zeros((8, 8))
    kin[6] = v
    kin[7] = spin
    sides = np.tile([1.0, -1.0], 4)
    loads.add_curving_kinematics(kin, np.full(8, 20.0), sides)
    np.testing.assert_allclose(kin[5], v / 300.0, rtol=1e-12)
    np.testing.assert_array_equal(kin[2], -sides * 0.005)


def test_curve_needs_rigid_wheelsets_and_the_staggered_coupling():
    """Flexible wheelsets with a curve are a ScenarioError naming track.alignment."""
    sc = curve_scenario(300.0, flex={"wheelsets": "flexible"})
    with pytest.raises(ScenarioError, match="curved or canted plan needs rigid wheelsets") as e:
        profile_loads_for(sc, VehicleTopology.from_scenario(sc), 100.0)
    assert e.value.key == "track.alignment"


@pytest.mark.slow
def test_transition_twist_unloads_the_wheels_as_the_primary_springs_say(monkeypatch):
    """The track twist of a cant ramp (50 mm over 40 m, 1.17e-3 rad/m of cant angle: 2.8e-3 rad over the 2.4 m
    wheelbase) on the front bogie, 8 m/s, level, smooth track, transition from the straight to R = 300 m.

    Hand calculation: the wheelsets follow the rails' roll -phi(s_i); each primary spring pair (vertical stiffness
    k_z at +-d_y from the wheelset centre) resists the wheelset's roll against the bogie frame with
    k_r = 2 k_z d_y^2, and the wheel loads balance that moment over the contact spacing 2 b. Within one bogie the
    frame's own roll cancels from the difference of its two wheelsets' left wheels::

        (Q_L1 - Q_L2)_twist = -k_r (phi_1 - phi_2) / (2 b)

    The simulation's twist part is the difference of two runs, with and without the roll term of the suspension
    offsets (ProfileLoads.TWIST), which removes the lateral curving effects common to both; compared over the last 0.5 s
    window of 4 s (both wheelsets on the ramp for 3 s), within 5 % (the primary dampers add c_z / k_z v / (2.4 m) =
    0.9 % at this speed; the roll also shifts the wheelsets laterally against the bogie, -rho p_z at the axle height,
    whose lateral forces reach the rails below the axle: right after the trailing wheelset enters the ramp the
    difference overshoots the hand value by up to 18 %, settling with the lateral modes within about 1.5 s).

    The same run (with the twist) obeys Newton's law across the track with the curve's uncompensated lateral
    acceleration at each body's own chainage: sum of the lateral wheel forces = car body mass x its recorded lateral
    acceleration (it holds a_q at its chainage) + sum over the other bodies of m (a_q(s_i) + their own lateral
    acceleration in the straightened coordinates: the wheelsets' from their recorded displacements, a bogie's the
    mean of its wheelsets'), 0.1 s means within 5 % of the largest M |a_q| (measured 2.8 %, 209 N of 7.4 kN, while
    the leading wheelset comes to its flange: the bogies' own lateral accelerations are not recorded and their
    wheelsets' mean stands for them). Measured twist over the last 0.5 s: -3640 N against the hand calculation's
    -3539 N (2.8 %)."""
    from rackfem.simulation.alignment_loads import ProfileLoads
    from rackfem.simulation.run import run_two_stage
    from rackfem.track.alignment import alignment_from_scenario
    from rackfem.vehicle.layout import VehicleLayout

    sc = transition_scenario()
    v = 8.0
    runs = {}
    for twist in (True, False):
        monkeypatch.setattr(ProfileLoads, "TWIST", twist)
        runs[twist] = run_two_stage(sc, v, 4.0)
    topo = VehicleTopology.from_scenario(sc)
    layout = VehicleLayout.from_scenario(sc)
    ref = topo.positions_m()
    al = alignment_from_scenario(sc)
    w1, w2 = topo.wheelset_rows[0], topo.wheelset_rows[1]
    link = next(ln for ln in topo.links_of("primary") if ln.lower == w1)
    d_y = abs(float(layout.primary_points[link.number - 1][1] - ref[w1, 1]))
    k_r = 2.0 * sc.vehicle.primary_vertical_stiffness_n_per_m * d_y ** 2
    b = layout.rail_crown_lateral_m
    r = runs[True]
    t = np.asarray(r.time)
    travel = np.asarray(r["travelled_distance"])
    # both wheelsets of the front bogie on the ramp (it starts at chainage 30 m): the rear one from 30 m on
    on_ramp = (ref[w2, 0] + travel > 30.5) & (ref[w1, 0] + travel < 69.5)
    assert np.count_nonzero(on_ramp) * (t[1] - t[0]) > 0.5, "the record must hold 0.5 s with the bogie on the ramp"

    def d_left(res):
        return np.asarray(res["wheel_1_normal_force"]) - np.asarray(res["wheel_3_normal_force"])

    twist_part = d_left(runs[True]) - d_left(runs[False])
    phi = lambda x: al.cant_angle_rad(x)  # noqa: E731 - chainage = track coordinate on the level
    hand = -k_r * (phi(ref[w1, 0] + travel) - phi(ref[w2, 0] + travel)) / (2.0 * b)
    sel = np.flatnonzero(on_ramp)
    last = sel[-int(round(0.5 / (t[1] - t[0]))):]
    assert abs(float(hand[last].mean())) > 2000.0  # a twist of kN, not noise
    assert float(twist_part[last].mean()) == pytest.approx(float(hand[last].mean()), rel=0.05)

    loads = profile_loads_for(sc, topo, 200.0)
    m = np.array([b_.mass_kg for b_ in topo.bodies])
    cb = topo.carbody_row
    x = ref[:, 0][None, :] + travel[:, None]
    a_q = loads.lateral_acceleration_m_per_s2(x, np.full(x.shape, v))
    # the other bodies' own lateral accelerations: the wheelsets' from their recorded displacements (second
    # differences), a bogie's as the mean of its wheelsets' (the stiff primary), a pinion's as its carrier's
    dt = t[1] - t[0]
    own = np.zeros(x.shape)
    for n_ws, row in enumerate(topo.wheelset_rows, start=1):
        own[:, row] = np.gradient(np.gradient(np.asarray(r[f"wheelset_{n_ws}_lateral_displacement"]), dt), dt)
    for bogie in {ln.upper for ln in topo.links_of("primary")}:
        own[:, bogie] = np.mean([own[:, ln.lower] for ln in topo.links_of("primary") if ln.upper == bogie], axis=0)
    for p in topo.pinions:
        own[:, p.body] = own[:, p.carrier]
    others = np.ones(len(m), dtype=bool)
    others[cb] = False
    expected = m[cb] * np.asarray(r["carbody_acc_y"]) + ((a_q + own)[:, others] * m[others]).sum(axis=1)
    lateral = sum(np.asarray(r[f"wheel_{k}_lateral_force"]) for k in range(1, 9))
    keep = t >= r.attrs["run_in_s"]
    scale = m.sum() * float(np.max(np.abs(a_q[keep])))
    n = int(round(0.1 / dt))
    dev = np.convolve(lateral[keep] - expected[keep], np.ones(n) / n, mode="valid")
    assert np.max(np.abs(dev)) < 0.05 * scale, (np.max(np.abs(dev)), scale, float(twist_part[last].mean()),
                                               float(hand[last].mean()))


@pytest.mark.slow
def test_slow_transition_follows_the_quasi_static_curving_theory():
    """A long transition traversed slowly: straight to R = 8000 m over 120 m at 8 m/s, level, no cant, smooth,
    conicity 0.1 (the case of the steady check above, whose curve this transition leads into).

    While the whole car is in the transition every body's curvature grows linearly with the distance travelled, so
    the quasi-static curving solution at each chainage (:func:`linear_curving` with the curvature at each body's
    chainage and the suspension geometry integrated from the curvature) is affine in the distance, and so is the
    simulation's response once the start transients have decayed, lagging by the lateral modes' settling time
    (about 1.6 s, 13 m) but with the same slope. The test compares the slopes (least squares over 60-124 m
    travelled, whole car in the transition from 22 m, three settling lengths later): the wheelsets' lateral
    displacements and yaw angles per metre within 10 % and 15 % of the largest, the tolerances of the steady
    check (the rails' lateral deflection, left out by the theory, and the differences of small yaw angles).
    Measured: 3.0 % and 6.1 % (docs/model.md, "Curve transitions")."""
    from rackfem.simulation.run import run_two_stage
    from rackfem.track.alignment import alignment_from_scenario

    rows = [{"type": "straight", "length_m": 30.0}, {"type": "transition", "length_m": 120.0},
            {"type": "curve", "length_m": 2000.0, "radius_m": 8000.0}]
    sc = transition_scenario(rows, contact={"conicity": 0.1})
    al = alignment_from_scenario(sc)
    kappa_at = lambda s: float(al.curvature_per_m(s))  # noqa: E731 - level: chainage = track coordinate
    v = 8.0
    d0, d1 = 60.0, 124.0
    theory = [linear_curving(sc, v, kappa_at, d) for d in (d0, d1)]
    slope_y = (theory[1]["lateral_m"] - theory[0]["lateral_m"]) / (d1 - d0)
    slope_psi = (theory[1]["yaw_rad"] - theory[0]["yaw_rad"]) / (d1 - d0)
    assert np.abs(theory[1]["lateral_m"]).max() < 0.5 * sc.contact.flange_clearance_m
    r = run_two_stage(sc, v, (d1 + 1.0) / v)
    d = np.asarray(r["travelled_distance"])  # from the start of the running stage (the record's start)
    win = (d >= d0) & (d <= d1)
    sim_y = np.array([np.polyfit(d[win], np.asarray(r[f"wheelset_{n}_lateral_displacement"])[win], 1)[0] for n in range(1, 5)])
    sim_psi = np.array([np.polyfit(d[win], np.asarray(r[f"wheelset_{n}_yaw"])[win], 1)[0] for n in range(1, 5)])
    np.testing.assert_allclose(sim_y, slope_y, atol=0.10 * np.abs(slope_y).max())
    np.testing.assert_allclose(sim_psi, slope_psi, atol=0.15 * np.abs(slope_psi).max())
