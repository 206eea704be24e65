"""Assemble the coupled train-track system in Exudyn from a scenario."""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass

import numpy as np

from rackfem.scenario import Scenario
from rackfem.simulation.coupling import DriveSchedule, TrainTrackCoupling
from rackfem.vehicle.builder import GRAVITY_M_PER_S2, VehicleModel, add_vehicle, gravity_vector
from rackfem.vehicle.layout import VehicleLayout

log = logging.getLogger(__name__)


@dataclass
class TrainTrackSystem:
    """Everything one run needs: the Exudyn system and the handles of its parts."""

    scenario: Scenario
    SC: object
    mbs: object
    track: object
    exudyn_track: object
    vehicle: VehicleModel
    coupling: TrainTrackCoupling
    stage1_damping: dict
    newton_iterations: int = 0
    jacobian_updates: int = 0
    flex: object = None  # ModalWheelsets when flex.wheelsets = "flexible" (rackfem.flex.modal_body)
    flex_pinion: object = None  # ModalPinion when flex.pinion = "flexible" (rackfem.flex.modal_body)
    rack_bars: object = None    # RackBars when track.rack_longitudinal_model = "segments" (rackfem.track.rack_bar)
    stage1_method: str = ""     # "static" or "dynamic": how stage 1 reached equilibrium (rackfem.simulation.run.equilibrate)
    static_info: dict = None    # the static solve's iterations and residual (rackfem.simulation.statics)
    springs: object = None      # LinearisedContactSprings of solver.coupling = "linearised" (rackfem.simulation.implicit)
    resistance_load: object = None  # stage-1 load on the car body: the running resistance of the stage-2 speed
    rack_entry: object = None   # RackEntry when rack_entry.enabled (rackfem.simulation.rack_entry)

    def start_running(self, speed_m_per_s: float, t_start_s: float) -> None:
        """Start stage 2 at ``t_start_s``: release the pinion drive, and give every vehicle body the
        forward speed and the wheelsets their rolling spin (initial state)."""
        import exudyn as exu

        self.coupling.drive.t_run_start_s = t_start_s  # the pinion stays locked until now
        if self.resistance_load is not None:  # the coupling's own running resistance takes over
            self.mbs.SetLoadParameter(self.resistance_load, "loadVector", [0.0, 0.0, 0.0])
        sd = self.mbs.systemData
        qd = np.array(sd.GetODE2Coordinates_t(exu.ConfigurationType.Initial))
        idx = self.vehicle.ode2_index
        qd[idx] = speed_m_per_s
        ws = idx[self.vehicle.topology.wheelset_rows]
        qd[ws + 4] = speed_m_per_s / self.vehicle.layout.wheel_radius_m  # local spin about the axle (y)
        for node in self.vehicle.damper_nodes:  # the points between secondary dampers and their bushes
            qd[self.mbs.GetNodeODE2Index(node)] = speed_m_per_s
        for spin in self.vehicle.spin_indices:  # the pinions on wheelsets roll on the rack
            if spin >= 0:
                qd[spin] = speed_m_per_s / self.vehicle.layout.pinion_pitch_radius_m
        sd.SetODE2Coordinates_t(qd, exu.ConfigurationType.Initial)
        sd.SetODE2Coordinates_t(qd, exu.ConfigurationType.Current)
        if self.flex is not None:  # gyroscopic term of the elastic modes at the nominal spin
            self.flex.set_spin(self.mbs, speed_m_per_s / self.vehicle.layout.wheel_radius_m)
        if self.rack_entry is not None:  # the piece ahead of the pinion, the adhesion drive, the pinion's overspeed
            self.rack_entry.start(self, speed_m_per_s)

    def offset_wheelsets_laterally(self, offsets_m: np.ndarray) -> None:
        """Add lateral displacements (m) to the wheelsets 1, 2, ... (initial and current configuration)."""
        import exudyn as exu

        sd = self.mbs.systemData
        idx = self.vehicle.ode2_index[self.vehicle.topology.wheelset_rows] + 1
        for config in (exu.ConfigurationType.Initial, exu.ConfigurationType.Current):
            q = np.array(sd.GetODE2Coordinates(config))
            q[idx] += offsets_m
            sd.SetODE2Coordinates(q, config)

    def set_stage1_damping(self, on: bool) -> None:
        """Switch the suspensions between their settling damping (stage 1) and Table 3 values."""
        for conn, (normal, settle) in self.stage1_damping.items():
            value = settle if on else normal
            self.mbs.SetObjectParameter(conn, "damping", list(value) if np.ndim(value) else float(value))
        if self.flex is not None:
            self.flex.set_stage1(self.mbs, on)
        if self.flex_pinion is not None:
            self.flex_pinion.set_stage1(self.mbs, on)


def _settling_damping(k: np.ndarray, c: np.ndarray, mass_kg: float, zeta: float = 0.7) -> np.ndarray:
    """Damping of at least ``zeta`` of critical for a mass on the spring (stage 1 only)."""
    return np.maximum(c, 2.0 * zeta * np.sqrt(k * mass_kg))


def static_wheel_load_n(scenario: Scenario) -> float:
    """Mean static wheel load ``Q0 = M g cos(theta) / 8`` of the car on the gradient (its 8 wheels), N."""
    return scenario.vehicle.total_mass_kg * GRAVITY_M_PER_S2 * math.cos(scenario.track.gradient_rad) / 8.0


def build_system(scenario: Scenario, speed_m_per_s: float, excitation_length_m: float | None = None,
                 callback=None) -> TrainTrackSystem:
    """Build track, vehicle and their coupling for a run at ``speed_m_per_s``.

    Parameters
    ----------
    scenario
        Resolved scenario.
    speed_m_per_s
        Running-stage speed (the drive schedule), m/s.
    excitation_length_m
        Distance the excitation profiles cover (the run distance); default track length + 20 m.
    callback
        ``callback(mbs, t)`` called at the end of every pre-step (the recorder), see
        :class:`~rackfem.simulation.coupling.TrainTrackCoupling`.

    Length: the build in the order Exudyn numbers its items (track, vehicle, flexible parts,
    contacts and meshes, excitation, coupling, solver hooks), one delimited block per part.
    """
    import exudyn as exu

    from rackfem.gear.mesh_force import PinionRackMesh
    from rackfem.track.fe_model import build_track_model
    from rackfem.track.exudyn_track import add_track_to_mbs

    SC = exu.SystemContainer()
    mbs = SC.AddSystem()
    theta = scenario.track.gradient_rad
    track = build_track_model(scenario.track)
    ex_track = add_track_to_mbs(mbs, track, gravity_m_per_s2=GRAVITY_M_PER_S2)
    layout = VehicleLayout.from_scenario(scenario)
    vehicle = add_vehicle(mbs, scenario, layout)
    flex = None
    if scenario.flex.wheelsets == "flexible":
        from rackfem.flex.modal_body import build_modal_wheelsets

        flex = build_modal_wheelsets(scenario, layout)
        flex.add_to_mbs(mbs)
    flex_pinion = None
    if scenario.flex.pinion == "flexible":
        from rackfem.flex.modal_body import build_modal_pinion

        flex_pinion = build_modal_pinion(scenario, layout)
        flex_pinion.add_to_mbs(mbs)

    from rackfem.track.rack_bar import build_rack_bars

    rack_bars = build_rack_bars(scenario.track, scenario.rack.pitch_m)
    if rack_bars is not None:
        rack_bars.add_to_mbs(mbs)
    meshes = []  # one mesh law per pinion, referred to its own reference position and static share
    for k in range(vehicle.topology.n_pinions):
        mesh = PinionRackMesh.from_parameters(scenario.rack, scenario.vehicle, time_step_s=scenario.solver.time_step_s,
                                              x_ref_m=float(layout.pinion_positions[k, 0]))
        static_normal = vehicle.loads.pinion_mesh_x_n[k] / mesh.cos_alpha
        if static_normal >= 0.0:
            mesh.theta_ref_rad = -mesh.static_approach_m(static_normal, 0.0) / mesh.base_radius_m
        else:  # downhill: the back flank holds the train (across the backlash)
            mesh.theta_ref_rad = (mesh.normal_backlash_m + mesh.static_approach_m(-static_normal, 0.0)) / mesh.base_radius_m
        meshes.append(mesh)
    mesh = meshes[0]
    from rackfem.contact.force_law import WheelRailContact

    wheel_rail = WheelRailContact.from_parameters(scenario.contact, rail_half_distance_m=layout.rail_crown_lateral_m,
                                                  time_step_s=scenario.solver.time_step_s, gauge_m=scenario.track.gauge_m,
                                                  static_wheel_load_n=static_wheel_load_n(scenario))
    rack_entry = None
    if scenario.rack_entry.enabled:  # the rack entry: the pinion meets the rack at the entry piece (rackfem.simulation.rack_entry)
        from rackfem.simulation.rack_entry import build_rack_entry, entry_drive

        drive = entry_drive(scenario, speed_m_per_s, layout.pinion_pitch_radius_m)
        rack_entry = build_rack_entry(scenario, vehicle, meshes[0], drive.schedule)
        rack_entry.piece.add_to_mbs(mbs)
    else:
        drive = DriveSchedule(t_run_start_s=math.inf, speed_m_per_s=speed_m_per_s,
                              pitch_radius_m=layout.pinion_pitch_radius_m, ramp_s=0.0)
    from rackfem.simulation.drive import build_drive

    drive = build_drive(scenario, drive, scenario.solver.time_step_s)  # the schedule itself unless drive.mode / the brake say otherwise
    v = scenario.vehicle
    mass_t = v.total_mass_kg / 1000.0

    def resistance(speed: float) -> float:
        return mass_t * (v.resistance_a_n_per_t + v.resistance_b_n_s_per_m_t * speed) + v.resistance_c_n_s2_per_m2 * speed * speed

    # stage 1 stands under the running resistance of the stage-2 speed (held by the rack), so that
    # stage 2 starts from the steady running load state (no pitch swing from a resistance step)
    from exudyn.utilities import LoadForceVector, MarkerBodyRigid

    cb_marker = mbs.AddMarker(MarkerBodyRigid(bodyNumber=vehicle.bodies[0], localPosition=[0.0, 0.0, 0.0]))
    resistance_load = mbs.AddLoad(LoadForceVector(markerNumber=cb_marker, loadVector=[-resistance(abs(speed_m_per_s)), 0.0, 0.0],
                                                  bodyFixed=False))
    springs = None
    if scenario.solver.coupling == "linearised":  # contact and mesh stiffness inside Newton (rackfem.simulation.implicit)
        if flex is not None or flex_pinion is not None:
            from rackfem.errors import ScenarioError

            raise ScenarioError("'linearised' supports rigid wheelsets and pinion only; use 'staggered' with flexible bodies",
                                key="solver.coupling")
        from rackfem.simulation.implicit import add_linearised_springs, check_supported

        check_supported(scenario)

        springs = add_linearised_springs(mbs, vehicle, ex_track, track.n_dofs)
    mbs.Assemble()
    vehicle.resolve_indices(mbs)
    from rackfem.excitation.builder import build_excitation

    excitation = build_excitation(scenario, excitation_length_m)
    for part in (flex, flex_pinion, rack_bars, rack_entry and rack_entry.piece):
        if part is not None:
            part.resolve_indices(mbs)
    coupling = TrainTrackCoupling(track=track, track_ode2=ex_track.ode2_indices, set_track_forces=ex_track.set_forces,
                                  vehicle=vehicle, wheel_rail=wheel_rail, mesh=meshes, drive=drive, resistance=resistance,
                                  time_step_s=scenario.solver.time_step_s, excitation=excitation if excitation.active else None,
                                  flex=flex, flex_pinion=flex_pinion, rack_bars=rack_bars, callback=callback,
                                  rail_relaxation_length_m=scenario.contact.rail_velocity_relaxation_length_m)
    coupling.rack_entry = rack_entry
    if flex is not None and flex.journal_coupling:  # two-way: the primary springs on the elastic journals
        coupling.attach_journal_springs(mbs)
    from rackfem.simulation.alignment_loads import profile_loads_for

    extent = float(np.max(coupling.ref_pos[:, 0])) + max(scenario.track.length_m, excitation_length_m or 0.0) + 20.0
    coupling.profile_loads = profile_loads_for(scenario, vehicle.topology, extent)  # None: constant gradient
    if coupling.profile_loads is not None and coupling.profile_loads.curved:  # steady curve: kinematic suspension offsets
        if springs is not None:
            from rackfem.errors import ScenarioError

            raise ScenarioError("a curved or canted plan is simulated with solver.coupling = 'staggered' only (the "
                                "linearised contact springs have no curve terms)", scenario.file, "solver.coupling")
        coupling.profile_loads.set_suspension_offsets(mbs, vehicle)
    if springs is None:
        if scenario.solver.contact_predictor == "taylor":  # the laws' own h/2 predictors give way to the state predictor
            from rackfem.simulation.implicit import disable_predictors

            for m in meshes:
                disable_predictors(wheel_rail, m)
            coupling.taylor_predictor = True
        elif scenario.solver.contact_predictor == "mesh_full_step":  # the mesh laws' predictor over the whole step
            for m in meshes:
                m.predictor_step_s = 2.0 * scenario.solver.time_step_s
        mbs.SetPreStepUserFunction(coupling)
    else:
        from rackfem.simulation.implicit import ImplicitPreStep, disable_predictors

        springs.resolve(coupling)
        disable_predictors(wheel_rail, mesh)
        mbs.SetPreStepUserFunction(ImplicitPreStep(coupling, springs))

    # stage-1 settling damping of the suspensions
    kp = np.array([v.primary_longitudinal_stiffness_n_per_m, v.primary_lateral_stiffness_n_per_m, v.primary_vertical_stiffness_n_per_m])
    cp = np.array([v.primary_longitudinal_damping_ns_per_m, v.primary_lateral_damping_ns_per_m, v.primary_vertical_damping_ns_per_m])
    ks = np.array([v.secondary_longitudinal_stiffness_n_per_m, v.secondary_lateral_stiffness_n_per_m, v.secondary_vertical_stiffness_n_per_m])
    cs = np.array([v.secondary_longitudinal_damping_ns_per_m, v.secondary_lateral_damping_ns_per_m, v.secondary_vertical_damping_ns_per_m])
    damping = {}
    for conn in vehicle.primary_connectors:
        damping[conn] = (cp, _settling_damping(kp, cp, v.bogie_mass_kg / 4 + v.wheelset_mass_kg / 2))
    for conn in vehicle.secondary_connectors:
        cs_main = np.array([cs[0], 0.0, 0.0]) if vehicle.damper_connectors else cs
        damping[conn] = (cs_main, _settling_damping(ks, cs, v.carbody_mass_kg / 4))
    for conn in vehicle.traction_connectors:
        kr = np.array([v.traction_rod_stiffness_n_per_m, 0.0, 0.0])
        cr = np.array([v.traction_rod_damping_ns_per_m, 0.0, 0.0])
        damping[conn] = (cr, _settling_damping(kr, cr, v.carbody_mass_kg / 2))
    for line in vehicle.pinions:  # the train's surge on the drive line(s), referred to the pinion
        if line.drive_spring < 0:
            continue
        kd, cd = v.drive_line_torsional_stiffness_n_m_per_rad, v.drive_line_torsional_damping_n_m_s_per_rad
        r2 = layout.pinion_pitch_radius_m ** 2
        damping[line.drive_spring] = (cd, float(_settling_damping(np.array([kd / r2]), np.array([cd / r2]), v.total_mass_kg)[0] * r2))
    log.info("system: %d track coordinates, %d vehicle nodes, gravity %s", track.n_dofs, len(vehicle.nodes), gravity_vector(theta))
    return TrainTrackSystem(scenario, SC, mbs, track, ex_track, vehicle, coupling, damping, flex=flex,
                            flex_pinion=flex_pinion, rack_bars=rack_bars, resistance_load=resistance_load, springs=springs,
                            rack_entry=rack_entry)
