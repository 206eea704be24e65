"""The rack entry in a run: the sprung entry piece, the adhesion drive and the handover to the pinion.

``rack_entry.enabled = true`` (docs/model.md, "Rack entry"). Stage 1 is unchanged (the train stands
on the rack, the pinion locked). From the start of stage 2 the train runs on adhesion and the
pinion meets the rack only at the entry piece:

* **Entry piece**: one rigid body with a vertical coordinate ``z_e`` (``Node1D`` with its mass),
  on a spring-damper to ground (``k``, ``c``, implicit in Exudyn) that presses it with the preload
  ``F_0`` up against a stop (``k_s``, damping ratio :data:`STOP_DAMPING_RATIO`, explicit)::

      m z_e'' + c z_e' + k z_e = F_0 - F_stop(z_e) - F_z,pinion,    F_stop = k_s z_e + c_s z_e'  for z_e > 0

  ``F_z,pinion`` is the vertical force of the pinion on the piece (the flank force's vertical part
  and the tooth-top force, :class:`~rackfem.gear.rack_entry.RackEntryLaw`). Pushed down, the piece
  carries ``F_0 + k |z_e|``. In stage 1 the preload is off and the piece rests at ``z_e = 0``.
* **Adhesion drive** (:class:`AdhesionDrive`): a PI speed controller on the car-body speed (the
  gains of :class:`~rackfem.simulation.drive.SpeedController` with the wheel radius and the train's
  mass with its wheelsets' inertia) puts an axle torque on each of ``adhesion_wheelsets`` (its
  reaction on the bogie frame); it starts at the balance ``(G + R) r_w``. After the engagement it
  holds its last torque and fades it out (half cosine) over ``handover_s``.
* **Pinion drive** (:class:`EntryDriveControl`): the prescribed motor speed is ``(1 + eps) v /
  r_p`` until the engagement; then the motor rotor is freed (its inertia on the drive line) and
  driven by a feed-forward torque rising (half cosine) to the balance ``(G + R) r_p`` over
  ``handover_s`` plus a PI speed controller on the motor speed with the reference ``v``.
"""

from __future__ import annotations

import json
import logging
import math
from dataclasses import dataclass

import numpy as np

from rackfem.gear.rack_entry import BEFORE_ENTRY, ON_TOOTH_TOP, RackEntryLaw
from rackfem.simulation.coupling import DriveSchedule
from rackfem.simulation.drive import DriveControl, pinion_drive_state

log = logging.getLogger(__name__)

#: damping ratio of the piece on its stop, ``c_s = 2 zeta sqrt(k_s m)``: a rubber-padded stop, well damped
#: (assumption; it only shortens the ringing of the piece after the preload is applied)
STOP_DAMPING_RATIO = 0.5


def half_cosine(tau_s: float, duration_s: float) -> float:
    """Smooth step from 0 (``tau <= 0``) to 1 (``tau >= duration``)."""
    if tau_s <= 0.0:
        return 0.0
    if tau_s >= duration_s:
        return 1.0
    return 0.5 * (1.0 - math.cos(math.pi * tau_s / duration_s))


@dataclass
class EntryDriveSchedule(DriveSchedule):
    """The prescribed motor before the engagement: ``(1 + eps) v / r_p`` from the start of stage 2 (``ramp_s`` must be 0);
    ``t_engaged_s`` is set by :meth:`RackEntry.advance` (state time of the engagement)."""

    speed_mismatch: float = 0.0
    t_engaged_s: float = math.inf

    def omega(self, t: float) -> float:
        if t < self.t_run_start_s:
            return 0.0
        return self.speed_m_per_s / self.pitch_radius_m * (1.0 + self.speed_mismatch)

    def angle(self, t: float) -> float:
        if t <= self.t_run_start_s:
            return 0.0
        return self.speed_m_per_s / self.pitch_radius_m * (1.0 + self.speed_mismatch) * (t - self.t_run_start_s)


class EntryDriveControl(DriveControl):
    """The pinion's motor at the entry: prescribed (:class:`EntryDriveSchedule`) until the engagement, then a free rotor
    (:class:`~rackfem.simulation.drive.DriveControl`, inertia ``drive.motor_inertia_kg_m2``) driven by the torque

        T_m = s(t) (G + R) r_p + PI(v - r_p (psi' - beta')),     s = half_cosine(t - t_e, handover_s)

    the feed-forward rising as the adhesion torque fades (the two sum to the balance ``G + R``), the PI speed controller
    of :class:`~rackfem.simulation.drive.SpeedController` (the ``drive.speed_controller_*`` gains) on the motor's own
    speed with the reference ``v``, its integrator starting at 0. At the engagement the rotor still turns ``eps`` fast:
    the controller brakes it (a kinematic motor would instead force the whole train to the overspeed at once)."""

    def __init__(self, scenario, schedule: EntryDriveSchedule, time_step_s: float, handover_s: float):
        from rackfem.simulation.drive import balance_tractive_force_n

        super().__init__(scenario, schedule, time_step_s)
        self.handover_s = float(handover_s)
        self.feed_forward_n_m = balance_tractive_force_n(scenario, schedule.speed_m_per_s) * self.r_p
        self.speed_ref_m_per_s = float(schedule.speed_m_per_s)

    def advance(self, coupling, mbs, t_end_of_step: float) -> float:
        """Free the rotor at the engagement and integrate it (the backward Euler step of :meth:`DriveControl.advance`);
        returns the rotor's inertia torque on the bogie (0 while prescribed)."""
        t = t_end_of_step - self.h
        te = self.schedule.t_engaged_s
        if t < self.schedule.t_run_start_s or t < te:
            return 0.0
        veh = coupling.vehicle
        phi, phi_dot, beta, beta_dot = pinion_drive_state(coupling, mbs)
        k, c = veh.drive_stiffness_n_m_per_rad, veh.drive_damping_n_m_s_per_rad
        if not self.free:
            self._free_rotor(beta, beta_dot, t)
            self.controller.start(0.0)
            log.info("rack entry: the pinion's motor freed at t = %.4f s (feed-forward to %.0f N m over %.2f s)", t,
                     self.feed_forward_n_m, self.handover_s)
        h, J = self.h, self.J
        t_drive = half_cosine(t - te, self.handover_s) * self.feed_forward_n_m + self.controller.step(
            self.speed_ref_m_per_s, (self.psi_dot - beta_dot) * self.r_p, h)
        phi_e = phi + h * phi_dot
        A = J / h + k * h + c
        rhs = J * self.psi_dot / h - k * (self.psi - phi_e - veh.drive_offset0_rad) + c * phi_dot + t_drive
        om1 = rhs / A
        extra = -J * (om1 - self.psi_dot) / h
        self.psi += h * om1
        self.psi_dot = om1
        self.a = self.psi - (beta + h * beta_dot)
        self.w = om1 - beta_dot
        self.torque_n_m = t_drive
        return extra


class EntryPiece:
    """The entry piece in Exudyn: a ``Node1D`` with its mass on a spring-damper to ground and one coordinate load."""

    def __init__(self, mass_kg: float, stiffness_n_per_m: float, damping_ns_per_m: float, preload_n: float,
                 stop_stiffness_n_per_m: float):
        self.mass_kg = float(mass_kg)
        self.k = float(stiffness_n_per_m)
        self.c = float(damping_ns_per_m)
        self.preload_n = float(preload_n)
        self.k_stop = float(stop_stiffness_n_per_m)
        self.c_stop = 2.0 * STOP_DAMPING_RATIO * math.sqrt(self.k_stop * self.mass_kg)
        self.node = self.load = -1
        self.ode2_index = -1
        self.preload_on = False
        self.stop_force_n = 0.0

    def add_to_mbs(self, mbs) -> None:
        from exudyn.utilities import CoordinateSpringDamper, LoadCoordinate, MarkerNodeCoordinate, Node1D, NodePointGround, ObjectMass1D

        ground = mbs.AddMarker(MarkerNodeCoordinate(nodeNumber=mbs.AddNode(NodePointGround()), coordinate=0))
        self.node = int(mbs.AddNode(Node1D(referenceCoordinates=[0.0], initialCoordinates=[0.0], initialVelocities=[0.0])))
        mbs.AddObject(ObjectMass1D(nodeNumber=self.node, mass=self.mass_kg))
        marker = mbs.AddMarker(MarkerNodeCoordinate(nodeNumber=self.node, coordinate=0))
        mbs.AddObject(CoordinateSpringDamper(markerNumbers=[ground, marker], stiffness=self.k, damping=self.c))
        self.load = int(mbs.AddLoad(LoadCoordinate(markerNumber=marker, load=0.0)))

    def resolve_indices(self, mbs) -> None:
        self.ode2_index = int(mbs.GetNodeODE2Index(self.node))

    def state(self, q: np.ndarray, qd: np.ndarray) -> tuple[float, float]:
        """``z_e`` (m, up) and its rate."""
        i = self.ode2_index
        return float(q[i]), float(qd[i])

    def load_n(self, z: float, zd: float, pinion_force_z_n: float, h: float) -> float:
        """The explicit load on the piece: preload, stop and the pinion's vertical force (``pinion_force_z_n`` on the
        pinion, up; the piece takes its opposite). The stop uses the predictor ``z + h/2 z'`` of the contact laws."""
        p = z + 0.5 * h * zd
        stop = max(0.0, self.k_stop * p + self.c_stop * zd) if p > 0.0 else 0.0
        self.stop_force_n = stop
        return (self.preload_n if self.preload_on else 0.0) - stop - pinion_force_z_n

    def set_load(self, mbs, value_n: float) -> None:
        mbs.SetLoadParameter(self.load, "load", float(value_n))


class AdhesionDrive:
    """Axle torques of the adhesion drive: a PI speed controller before the engagement, faded out after it.

    Parameters
    ----------
    kp, ki
        Gains (N m per m/s, N m per m) of the total axle torque.
    wheelset_rows, bogie_rows
        Rows of the driven wheelsets and of the bogie frame that carries each one.
    handover_s
        Fade-out time after the engagement.
    """

    def __init__(self, kp: float, ki: float, wheelset_rows, bogie_rows, handover_s: float):
        from rackfem.simulation.drive import SpeedController

        self.controller = SpeedController(kp, ki, math.inf, math.inf)
        self.wheelset_rows = [int(r) for r in wheelset_rows]
        self.bogie_rows = [int(r) for r in bogie_rows]
        self.handover_s = float(handover_s)
        self.torque_n_m = 0.0          # total axle torque of the last step
        self.held_n_m = math.nan       # the torque at the engagement (faded out)
        self.speed_ref_m_per_s = 0.0

    def start(self, torque_n_m: float, speed_ref_m_per_s: float) -> None:
        """Preset the integrator to ``torque_n_m`` (the balance: no start transient) and the reference speed."""
        self.controller.start(torque_n_m)
        self.torque_n_m = float(torque_n_m)
        self.speed_ref_m_per_s = float(speed_ref_m_per_s)

    def step(self, speed_m_per_s: float, h: float, t: float, t_engaged_s: float) -> float:
        """The total axle torque of the step at state time ``t`` (N m)."""
        if t < t_engaged_s:
            self.torque_n_m = self.controller.step(self.speed_ref_m_per_s, speed_m_per_s, h)
        else:
            if math.isnan(self.held_n_m):
                self.held_n_m = self.torque_n_m
            self.torque_n_m = self.held_n_m * (1.0 - half_cosine(t - t_engaged_s, self.handover_s))
        return self.torque_n_m

    def add_to(self, f_v: np.ndarray) -> None:
        """Add the axle torques (body-frame y of each wheelset) and their reactions on the bogie frames to ``f_v`` (n, 6)."""
        share = self.torque_n_m / len(self.wheelset_rows)
        for w, b in zip(self.wheelset_rows, self.bogie_rows):
            f_v[w, 4] += share
            f_v[b, 4] -= share


class RackEntry:
    """The rack entry of a run: law, piece, drives and the record of its quantities (see the module docstring)."""

    QUANTITIES = ("piece_deflection", "top_force", "push_down_force", "region", "adhesion_torque", "engagement_depth")

    def __init__(self, law: RackEntryLaw, piece: EntryPiece, adhesion: AdhesionDrive, schedule: EntryDriveSchedule,
                 chainage_m: float, time_step_s: float):
        self.law = law
        self.piece = piece
        self.adhesion = adhesion
        self.schedule = schedule
        self.chainage_m = float(chainage_m)
        self.h = float(time_step_s)
        self.pinion_force_z_n = 0.0     # vertical force on the pinion from the piece (last evaluation)
        self.region = BEFORE_ENTRY
        self.depth_m = 0.0
        self.top_force_n = 0.0
        self.t_arrival_s = math.inf
        self.x_arrival_m = math.nan
        self.peak_tooth_force_n = 0.0   # largest flank (tooth) force from the arrival on, at the step rate
        self.t_peak_s = math.nan
        self._left_on_top = False
        self._rows: list[tuple] = []

    # ------------------------------------------------------------------ life cycle
    def active(self, t: float) -> bool:
        """The entry acts in stage 2 only (stage 1 stands on the rack as without it)."""
        return t >= self.schedule.t_run_start_s

    def start(self, system, speed_m_per_s: float) -> None:
        """Start of stage 2: place the piece ``entry_chainage_m`` ahead of the pinion, the pinion's overspeed, the
        adhesion torque at the balance ``(G + R) r_w``, the piece's preload on."""
        import exudyn as exu

        from rackfem.simulation.drive import balance_tractive_force_n

        c = system.coupling
        sd = system.mbs.systemData
        q = sd.GetODE2Coordinates()
        row = c.pinion_rows[0]
        x_p = float(c.ref_pos[row, 0] + q[c.vidx[row, 0]])
        self.law.x_e = x_p + self.chainage_m
        qd = np.array(sd.GetODE2Coordinates_t(exu.ConfigurationType.Initial))
        spin = c.spin_indices[0]
        qd[spin] = speed_m_per_s * (1.0 + self.schedule.speed_mismatch) / system.vehicle.layout.pinion_pitch_radius_m
        sd.SetODE2Coordinates_t(qd, exu.ConfigurationType.Initial)
        sd.SetODE2Coordinates_t(qd, exu.ConfigurationType.Current)
        r_w = system.vehicle.layout.wheel_radius_m
        self.adhesion.start(balance_tractive_force_n(system.scenario, speed_m_per_s) * r_w, speed_m_per_s)
        self.piece.preload_on = True
        log.info("rack entry: piece from x = %.2f m (%.2f m ahead of the pinion), adhesion torque %.0f N m", self.law.x_e,
                 self.chainage_m, self.adhesion.torque_n_m)

    # ------------------------------------------------------------------ per step
    def contact(self, q, qd, theta, theta_d, x_p, vx_p, dz_p, vz_p, rack_ux, rack_uz, rack_vz, rack_vx, t):
        """The entry contact of pinion 1 (:class:`~rackfem.gear.rack_entry.EntryContact`); on the piece its own
        coordinate is added to the rack's deflection (``rack_uz``, ``rack_vz``: the piece's springs stand on the track)."""
        law = self.law
        if law.on_piece(x_p):  # the piece on its springs on the track's rack supports
            z, zd = self.piece.state(q, qd)
            rack_uz, rack_vz = rack_uz + z, rack_vz + zd
        out = law.evaluate(theta, theta_d, x_p, vx_p, dz_p, vz_p, rack_ux, rack_vx, rack_uz, rack_vz)
        if out.region != BEFORE_ENTRY and not math.isfinite(self.t_arrival_s):
            self.t_arrival_s, self.x_arrival_m = t, x_p
        self.pinion_force_z_n = out.mesh.force_z_N if out.on_piece else 0.0
        if out.mesh.normal_force_N > self.peak_tooth_force_n:
            self.peak_tooth_force_n, self.t_peak_s = float(out.mesh.normal_force_N), t
        self.region, self.depth_m, self.top_force_n = out.region, out.depth_m, out.top_force_N
        if out.region == ON_TOOTH_TOP and not out.on_piece and out.top_force_N > 0.0 and not self._left_on_top:
            self._left_on_top = True  # the fixed rack cannot yield: the tooth-top force is the full overlap's (warned once)
            log.warning("rack entry: the pinion left the piece on a tooth top at t = %.4f s", t)
        return out

    def advance(self, coupling, q, qd, t: float) -> None:
        """Once per step before the forces: the engagement time and the adhesion torque of the step."""
        if not self.active(t):
            return
        if self.law.engaged and not math.isfinite(self.schedule.t_engaged_s):
            self.schedule.t_engaged_s = t
            log.info("rack entry: engaged at t = %.4f s (%.3f m past the piece's start)", t,
                     float(coupling.ref_pos[coupling.pinion_rows[0], 0] + q[coupling.vidx[coupling.pinion_rows[0], 0]]) - self.law.x_e)
        v = float(qd[coupling.vidx[coupling.carbody_row, 0]])
        self.adhesion.step(v, self.h, t, self.schedule.t_engaged_s)

    def add_loads(self, f_v: np.ndarray, t: float) -> None:
        """The adhesion axle torques into the vehicle's force vector (n, 6)."""
        if self.active(t):
            self.adhesion.add_to(f_v)

    def set_piece_load(self, mbs, q, qd) -> None:
        z, zd = self.piece.state(q, qd)
        self.piece.set_load(mbs, self.piece.load_n(z, zd, self.pinion_force_z_n, self.h))

    # ------------------------------------------------------------------ record
    def record(self, mbs) -> None:
        """One row of the entry's quantities (called with the recorder, at the same steps)."""
        z, _ = self.piece.state(mbs.systemData.GetODE2Coordinates(copy=False), mbs.systemData.GetODE2Coordinates_t(copy=False))
        self._rows.append((-z, self.top_force_n, self.pinion_force_z_n, float(self.region), self.adhesion.torque_n_m,
                           self.depth_m))

    def signals(self, decimation: int) -> dict[str, np.ndarray]:
        """The recorded quantities as signals (:data:`rackfem.results.signals.RACK_ENTRY_SIGNALS`), decimated as the others."""
        from rackfem.results.signals import RACK_ENTRY_SIGNALS
        from rackfem.simulation.decimation import decimate_signals

        data = np.array(self._rows, dtype=float).reshape(-1, len(self.QUANTITIES))
        raw = {s.name: data[:, s.index] for s in RACK_ENTRY_SIGNALS}
        return decimate_signals(raw, decimation, sampled=tuple(s.name for s in RACK_ENTRY_SIGNALS if s.sampled))

    def summary(self) -> dict:
        """Arrival, engagement (times from the start of stage 2) and the peaks at the step rate (before decimation):
        the result attribute ``rack_entry_json``. ``peak_tooth_force_n``: the largest flank force from the arrival on."""
        data = np.array(self._rows, dtype=float).reshape(-1, len(self.QUANTITIES))
        t0 = self.schedule.t_run_start_s
        return {"entry_x_m": self.law.x_e, "arrival_time_s": self.t_arrival_s - t0, "engagement_time_s": self.schedule.t_engaged_s - t0,
                "engaged": bool(self.law.engaged), "phase_offset": self.law.phase_offset,
                "peak_tooth_force_n": self.peak_tooth_force_n, "peak_tooth_force_time_s": self.t_peak_s - t0,
                "speed_mismatch": self.schedule.speed_mismatch,
                "max_piece_deflection_m": float(data[:, 0].max()) if len(data) else math.nan,
                "max_top_force_n": float(data[:, 1].max()) if len(data) else math.nan,
                "max_push_down_force_n": float(data[:, 2].max()) if len(data) else math.nan}


def rack_entry_json(entry: RackEntry) -> str:
    """``rack_entry_json`` of a result: :meth:`RackEntry.summary` (times from the start of stage 2)."""
    return json.dumps(entry.summary(), default=float)


def entry_drive(scenario, speed_m_per_s: float, pitch_radius_m: float) -> EntryDriveControl:
    """The pinion's drive of a run with the entry (stage 2 not yet started): :class:`EntryDriveControl` around its
    :class:`EntryDriveSchedule`."""
    e = scenario.rack_entry
    schedule = EntryDriveSchedule(t_run_start_s=math.inf, speed_m_per_s=speed_m_per_s, pitch_radius_m=pitch_radius_m, ramp_s=0.0,
                                  speed_mismatch=e.speed_mismatch)
    return EntryDriveControl(scenario, schedule, scenario.solver.time_step_s, e.handover_s)


def build_rack_entry(scenario, vehicle, mesh, schedule: EntryDriveSchedule) -> RackEntry | None:
    """The :class:`RackEntry` of ``scenario`` (None unless ``rack_entry.enabled``); the piece still to be added to the system."""
    e = scenario.rack_entry
    if not e.enabled:
        return None
    from rackfem.analysis.rack_safety import working_depth_m
    from rackfem.simulation.drive import translating_mass_kg

    law = RackEntryLaw(mesh, working_depth_m=working_depth_m(mesh.geometry), entry_x_m=math.inf, piece_length_m=e.piece_length_m,
                       ramp_length_m=e.ramp_length_m, top_stiffness_n_per_m=e.tooth_top_stiffness_n_per_m, phase_offset=e.phase_offset)
    piece = EntryPiece(e.piece_mass_kg, e.spring_stiffness_n_per_m, e.damping_ns_per_m, e.spring_preload_n, e.stop_stiffness_n_per_m)
    d, v = scenario.drive, scenario.vehicle
    r_w = scenario.contact.wheel_radius_m
    m_eff = translating_mass_kg(scenario) + 4.0 * v.wheelset_inertia_y_kg_m2 / r_w ** 2
    w = 2.0 * math.pi * d.speed_controller_bandwidth_hz
    topo = vehicle.topology
    ws_rows = [int(topo.wheelset_rows[int(n) - 1]) for n in e.adhesion_wheelsets]
    bogie_rows = [int(topo.bodies[r].carrier) for r in ws_rows]
    adhesion = AdhesionDrive(2.0 * d.speed_controller_damping_ratio * w * m_eff * r_w, w * w * m_eff * r_w, ws_rows, bogie_rows,
                             e.handover_s)
    return RackEntry(law, piece, adhesion, schedule, e.entry_chainage_m, scenario.solver.time_step_s)
