"""Tests of the rack-entry contact law (rackfem.gear.rack_entry) with the entry piece (rackfem.simulation.rack_entry).

Each test states its tolerance and why. References: the series spring law of the piece pushed
down by a tooth standing on a tooth top, and the undamped mass-spring impact of a rigid pinion
hitting the flank, ``F_peak = dv sqrt(k m_eq)``.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from rackfem.analysis.rack_safety import working_depth_m
from rackfem.gear import PinionRackMesh, StrubGeometry, build_mesh_stiffness_table, line_of_action_equivalent_mass_kg
from rackfem.gear.mesh_stiffness import MeshStiffnessTable, ToothStiffnessModel
from rackfem.gear.rack_entry import BEFORE_ENTRY, IN_GAP, ON_TOOTH_TOP, RAMP_CLEARANCE_M, RackEntryLaw, tooth_drop_distance_m

H = 1.0e-4  # time step of the runs (solver.time_step_s)
I_PINION = 105.6  # pinion inertia about its axle, kg m^2 (vehicle.pinion_inertia_y_kg_m2)


@pytest.fixture(scope="module")
def geo() -> StrubGeometry:
    return StrubGeometry()


@pytest.fixture(scope="module")
def table(geo):
    return build_mesh_stiffness_table(geo, ToothStiffnessModel())


def _law(geo, table, phase: float, *, predictor_s: float = H, damping_ratio: float = 0.07, mesh_table=None) -> RackEntryLaw:
    mesh = PinionRackMesh(geo, mesh_table or table, equivalent_mass_kg=line_of_action_equivalent_mass_kg(I_PINION, geo.base_radius_m),
                          damping_ratio=damping_ratio, predictor_step_s=predictor_s)
    return RackEntryLaw(mesh, working_depth_m=working_depth_m(geo), entry_x_m=1.0, piece_length_m=3.5, ramp_length_m=1.0,
                        top_stiffness_n_per_m=1.0e9, phase_offset=phase)


def test_regions_and_continuity_at_the_gap_edge(geo, table):
    """Before the entry nothing; phase 0 is a gap, 0.5 a tooth top; at the tooth tops (a = h_w) the flank and
    top laws are both 0 at the edge of the gap: exact zeros (no tolerance)."""
    law = _law(geo, table, 0.0, predictor_s=0.0)
    assert law.evaluate(0.0, 0.0, 0.5, 0.0).region == BEFORE_ENTRY
    x = 2.5  # past the ramp
    c = law.evaluate(x / geo.pitch_radius_m, 0.0, x, 0.0)
    assert c.region == IN_GAP and c.mesh.normal_force_N == 0.0 and c.top_force_N == 0.0  # centred in the gap: backlash
    top = _law(geo, table, 0.5, predictor_s=0.0)
    c = top.evaluate(x / geo.pitch_radius_m, 0.0, x, 0.0)
    assert c.region == ON_TOOTH_TOP and c.top_force_N == pytest.approx(1.0e9 * working_depth_m(geo), rel=1e-12)
    # the tooth at the gap edge with its tip at the tops: d - c = b_n / 2 + sin(a) h_w, a = h_w
    h_w = law.h_w
    edge = law.gap_half_width_m / law.mesh.base_pitch_m
    for side in (edge - 1e-9, edge + 1e-9):
        e = _law(geo, table, side, predictor_s=0.0)
        c = e.evaluate(x / geo.pitch_radius_m, 0.0, x, 0.0, dz_m=h_w)
        assert c.mesh.normal_force_N <= 1.0e9 * 1e-9 * 1.01 and c.top_force_N == 0.0
    # the ramp: the front lowered by h_w + clearance, the nominal height past it
    assert law.ramp_m_at(1.0) == pytest.approx(h_w + RAMP_CLEARANCE_M, rel=1e-12) and law.ramp_m_at(2.0) == 0.0


def _push_down_run(geo, table, holds_m, k, preload, k_stop=1e8, m=250.0, move_s=0.15, settle_s=0.1):
    """The entry piece in Exudyn, pushed down by a pinion standing on a tooth top, moved along the ramp (smoothly, over
    ``move_s``) from the piece's start to each of ``holds_m`` and held there for ``settle_s``; returns (overlap,
    piece z, top force) at the end of each hold."""
    import exudyn as exu

    from rackfem.simulation.rack_entry import EntryPiece

    law = _law(geo, table, 0.5)
    piece = EntryPiece(m, k, 2.0 * math.sqrt(k * m), preload, k_stop)
    SC = exu.SystemContainer()
    mbs = SC.AddSystem()
    piece.add_to_mbs(mbs)
    mbs.Assemble()
    piece.resolve_indices(mbs)
    piece.preload_on = True
    state = {"from": law.x_e, "to": law.x_e, "t0": 0.0, "top": 0.0}

    def pre_step(mbs, t_end):
        sd = mbs.systemData
        q, qd = sd.GetODE2Coordinates(), sd.GetODE2Coordinates_t()
        z, zd = piece.state(q, qd)
        u = min(1.0, (t_end - H - state["t0"]) / move_s)
        x = state["from"] + (state["to"] - state["from"]) * u * u * (3.0 - 2.0 * u)
        c = law.evaluate(x / geo.pitch_radius_m, 0.0, x, 0.0, rack_uz_m=z, rack_vz_m_per_s=zd)
        state["top"] = c.top_force_N
        piece.set_load(mbs, piece.load_n(z, zd, c.mesh.force_z_N, H))
        return True

    mbs.SetPreStepUserFunction(pre_step)
    sims = exu.SimulationSettings()
    sims.timeIntegration.verboseMode = 0
    sims.solution.file.write = False
    sims.timeIntegration.generalizedAlpha.spectralRadius = 0.8
    out = []
    t = 0.0
    for x in holds_m:
        state.update({"from": state["to"], "to": x, "t0": t})
        sims.timeIntegration.startTime = t
        sims.timeIntegration.endTime = t + move_s + settle_s
        sims.timeIntegration.numberOfSteps = int(round((move_s + settle_s) / H))
        mbs.SolveDynamic(sims)
        sd = mbs.systemData
        sd.SetSystemState(sd.GetSystemState(exu.ConfigurationType.Current), exu.ConfigurationType.Initial)
        t += move_s + settle_s
        z, _ = piece.state(sd.GetODE2Coordinates(), sd.GetODE2Coordinates_t())
        out.append((law.h_w - law.ramp_m_at(x), z, state["top"]))
    return out


def test_tooth_on_tooth_push_down_is_the_spring_law(geo, table):
    """A tooth standing on a tooth top pushes the piece down: at rest the piece's spring force equals the tooth-top force,
    ``F_0 - k z = k_t (o + z)``, so ``z = (F_0 - k_t o) / (k_t + k)`` for the overlap ``o = h_w - r(x)``.

    Tolerance 1e-6 relative: the static state of the implicit integration after 0.1 s of settling (the piece's stiff
    mode on the tooth top, 2000 rad/s with 13 % damping, has decayed by e^-26); round-off of the 1e9 N/m contact
    is 1e-12. The preload shifts the force by F_0 exactly; without preload it is ``k |z|``."""
    k, kt = 2.0e5, 1.0e9
    for preload in (0.0, 15.0e3):
        res = _push_down_run(geo, table, [1.3, 1.6, 2.2], k, preload)
        for o, z, top in res:
            assert o > 0.0
            z_ref = (preload - kt * o) / (kt + k)
            assert z == pytest.approx(z_ref, rel=1e-6)
            assert top == pytest.approx(preload - k * z, rel=1e-6)  # the spring (and preload) force of the piece
            assert top == pytest.approx(kt * (o + z), rel=1e-6)
        assert res[-1][0] == pytest.approx(working_depth_m(geo), rel=1e-12)  # past the ramp: the full working depth
        assert -res[-1][1] == pytest.approx(working_depth_m(geo) - preload / kt, rel=1e-3)  # pushed down by (almost) h_w


def test_flank_engagement_impact_against_mass_spring_closed_form(geo, table):
    """A rigid pinion (rotation only, inertia I; centre moving at v, the rack held) arrives centred in a gap with the
    speed mismatch eps, drifts across the backlash and hits the driving flank with ``dv = eps v cos(alpha)`` along the
    line of action: peak ``dv sqrt(k m_eq)``, ``m_eq = I / r_b^2``, for a constant mesh stiffness ``k`` and no damping.

    Also the contact point: the first contact after ``b_n / (2 eps cos(alpha))`` of track past the arrival.
    Tolerance 1e-4: velocity Verlet with 4000 steps per period of the impact (error of order (omega h)^2 / 24 = 1e-7)
    and the peak sampled at that step; the position of the first contact to one step of travel."""
    k = 1.0e9
    const = MeshStiffnessTable(table.phase_m, np.full_like(table.stiffness_N_per_m, k), table.pairs_in_contact, table.base_pitch_m,
                               table.path_length_m, table.pitch_point_position_m, table.pair_position_m, table.pair_stiffness_N_per_m)
    law = _law(geo, table, 0.0, predictor_s=0.0, damping_ratio=0.0, mesh_table=const)
    m_eq = line_of_action_equivalent_mass_kg(I_PINION, geo.base_radius_m)
    v, eps = 5.0, 0.01
    ca = law.mesh.cos_alpha
    dv = eps * v * ca
    period = 2.0 * math.pi * math.sqrt(m_eq / k)
    h = period / 4000.0
    x0 = 2.2  # past the ramp, on the piece
    theta, omega = x0 / geo.pitch_radius_m, (1.0 + eps) * v / geo.pitch_radius_m
    t, x = 0.0, x0

    def torque(theta, omega, x):
        return law.evaluate(theta, omega, x, v).mesh

    m = torque(theta, omega, x)
    assert m.normal_force_N == 0.0
    first_x, peak = None, 0.0
    t_end = law.mesh.normal_backlash_m / (2.0 * dv) + period
    while t < t_end:
        a = m.torque_N_m / I_PINION
        omega_half = omega + 0.5 * h * a
        theta += h * omega_half
        t += h
        x = x0 + v * t
        m = torque(theta, omega_half, x)
        omega = omega_half + 0.5 * h * m.torque_N_m / I_PINION
        if m.normal_force_N > 0.0 and first_x is None:
            first_x = x
        peak = max(peak, m.normal_force_N)
    assert peak == pytest.approx(dv * math.sqrt(k * m_eq), rel=1e-4)
    assert first_x - x0 == pytest.approx(law.mesh.normal_backlash_m / (2.0 * eps * ca), abs=v * h)
    # elastic impact of the pinion alone: it leaves the flank with the relative speed reversed (energy kept to 1e-6)
    assert omega == pytest.approx((1.0 - eps) * v / geo.pitch_radius_m, rel=1e-6)


def test_drop_distance_closed_form(geo, table):
    """The tooth on a top reaches a gap after (p_b - w - phi p_b) / (eps cos(alpha)) of track (w the gap half width);
    already in a gap: 0; no mismatch: never. Exact arithmetic (rel 1e-12)."""
    law = _law(geo, table, 0.5)
    pb, w, ca = law.mesh.base_pitch_m, law.gap_half_width_m, law.mesh.cos_alpha
    assert law.drop_distance_m(0.02) == pytest.approx((0.5 * pb - w) / (0.02 * ca), rel=1e-12)
    assert tooth_drop_distance_m(pb, w, ca, 0.05, 0.02) == 0.0
    assert tooth_drop_distance_m(pb, w, ca, 0.5, 0.0) == math.inf
    assert tooth_drop_distance_m(pb, w, ca, 0.3, -0.02) == pytest.approx((0.3 * pb - w) / (0.02 * ca), rel=1e-12)
