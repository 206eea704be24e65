"""The staggered coupling of vehicle and track: contact and mesh forces in one pre-step function.

At the start of every time step the function reads the system coordinates once as arrays,
evaluates the wheel-rail contacts and the pinion-rack meshes (the wheels and pinions of the
vehicle's topology, :mod:`rackfem.vehicle.topology`: 8 and 1 for the rack car) at their moving
contact points on the flexible rails and rack (the beams' own interpolation weights: Hermite, or the Timoshenko IIE
displacement field, ``TrackModel.weight_polynomials``), and writes the forces into the
force-only GenericODE2 objects of the track (distributed with the same shape functions) and of
the vehicle. docs/performance.md: this staggered scheme needs the predictor delta + h/2 delta_dot in
the Hertz law to be stable; it is used here for the wheels and the mesh. With the pinion on a
wheelset the mesh angle is the pinion's spin coordinate and the mesh torque acts on it; the
drive line itself is an implicit Exudyn spring-damper whose motor angle is set every step. With
rack bars (:mod:`rackfem.track.rack_bar`) the bar under the pinion moves the rack flank along x
and takes the mesh reaction.
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass, field

import numpy as np

from rackfem.vehicle.builder import VehicleModel, rotation_matrices

log = logging.getLogger(__name__)


@dataclass
class DriveSchedule:
    """Prescribed drive rotation relative to the bogie, referred to the pinion.

    With the pinion on the bogie it is the pinion's own angle; with the pinion on a wheelset it is
    the motor angle at the bogie end of the drive line (:meth:`TrainTrackCoupling.update_drive_line`).
    Stage 1 (``t < t_run_start``): locked, angle 0. Stage 2: speed ramps smoothly (half cosine) to
    ``v / r_pitch`` over ``ramp_s``, then stays constant.
    """

    t_run_start_s: float
    speed_m_per_s: float
    pitch_radius_m: float
    ramp_s: float

    def omega(self, t: float) -> float:
        """Pinion speed relative to the bogie (rad/s)."""
        tau = t - self.t_run_start_s
        if tau < 0.0:
            return 0.0
        w = self.speed_m_per_s / self.pitch_radius_m
        if self.ramp_s > 0 and tau < self.ramp_s:
            return w * 0.5 * (1.0 - math.cos(math.pi * tau / self.ramp_s))
        return w

    def angle(self, t: float) -> float:
        """Pinion angle relative to the bogie (rad), the integral of :meth:`omega`."""
        tau = t - self.t_run_start_s
        if tau <= 0.0:
            return 0.0
        w = self.speed_m_per_s / self.pitch_radius_m
        T = self.ramp_s
        if T > 0 and tau < T:
            return w * 0.5 * (tau - T / math.pi * math.sin(math.pi * tau / T))
        return w * (tau - 0.5 * T)


def _pinion_1(array_name: str, cast, doc: str) -> property:
    """A read-only property: pinion 1's entry of the per-pinion array ``array_name`` (the one-pinion names)."""
    return property(lambda self: cast(getattr(self, array_name)[0]), doc=doc)


@dataclass
class CouplingState:
    """Quantities of the last evaluation, read by the recorder (arrays are overwritten).

    Wheel arrays have one entry per wheel, the ``pinion_*`` arrays one per pinion of the vehicle's
    topology (:meth:`for_topology`); ``mesh_force_n``, ``mesh_fx_n``, ... are pinion 1's.
    """

    t: float = 0.0
    wheel_normal_n: np.ndarray = field(default_factory=lambda: np.zeros(8))
    wheel_lateral_n: np.ndarray = field(default_factory=lambda: np.zeros(8))
    wheel_longitudinal_n: np.ndarray = field(default_factory=lambda: np.zeros(8))
    wheel_penetration_m: np.ndarray = field(default_factory=lambda: np.zeros(8))
    pinion_mesh_force_n: np.ndarray = field(default_factory=lambda: np.zeros(1))
    pinion_mesh_fx_n: np.ndarray = field(default_factory=lambda: np.zeros(1))
    pinion_mesh_fz_n: np.ndarray = field(default_factory=lambda: np.zeros(1))
    pinion_mesh_stiffness_n_per_m: np.ndarray = field(default_factory=lambda: np.zeros(1))
    pinion_mesh_state: np.ndarray = field(default_factory=lambda: np.zeros(1, dtype=np.int64))
    pinion_lift_m: np.ndarray = field(default_factory=lambda: np.zeros(1))  # centre distance above nominal (delta_a)
    resistance_n: float = 0.0
    diverged: str = ""

    @classmethod
    def for_topology(cls, topology) -> "CouplingState":
        """Arrays sized for the wheels and pinions of a :class:`~rackfem.vehicle.topology.VehicleTopology`."""
        nw, npn = topology.n_wheels, topology.n_pinions
        return cls(wheel_normal_n=np.zeros(nw), wheel_lateral_n=np.zeros(nw), wheel_longitudinal_n=np.zeros(nw),
                   wheel_penetration_m=np.zeros(nw), pinion_mesh_force_n=np.zeros(npn), pinion_mesh_fx_n=np.zeros(npn),
                   pinion_mesh_fz_n=np.zeros(npn), pinion_mesh_stiffness_n_per_m=np.zeros(npn),
                   pinion_mesh_state=np.zeros(npn, dtype=np.int64), pinion_lift_m=np.zeros(npn))

    def set_mesh(self, k: int, m) -> None:
        """Store the mesh force ``m`` (:class:`~rackfem.gear.mesh_force.MeshForce`) of pinion ``k`` (0-based)."""
        self.pinion_mesh_force_n[k], self.pinion_mesh_fx_n[k], self.pinion_mesh_fz_n[k] = m.normal_force_N, m.force_x_N, m.force_z_N
        self.pinion_mesh_stiffness_n_per_m[k], self.pinion_mesh_state[k] = m.stiffness_N_per_m, m.state

    mesh_force_n = _pinion_1("pinion_mesh_force_n", float, "Normal tooth force of pinion 1, N.")
    mesh_fx_n = _pinion_1("pinion_mesh_fx_n", float, "Mesh force on pinion 1 along x, N.")
    mesh_fz_n = _pinion_1("pinion_mesh_fz_n", float, "Mesh force on pinion 1 along z, N.")
    mesh_stiffness_n_per_m = _pinion_1("pinion_mesh_stiffness_n_per_m", float, "Mesh stiffness of pinion 1, N/m.")
    mesh_state = _pinion_1("pinion_mesh_state", int, "Contact state of pinion 1.")


class TrainTrackCoupling:
    """The pre-step user function: all contact and mesh forces of one time step.

    The wheels, wheelsets and pinions are those of the vehicle's
    :class:`~rackfem.vehicle.topology.VehicleTopology` (``vehicle.topology``): every wheel on its
    rail, every pinion on the one rack, each with its own mesh evaluator. All arguments are keywords.

    Parameters
    ----------
    track
        The :class:`~rackfem.track.fe_model.TrackModel` (interpolation and load distribution).
    track_ode2
        Global ODE2 index of every track coordinate, in the track model's numbering.
    set_track_forces
        Callable writing a (n_track_dofs,) force vector into the track's force objects.
    vehicle
        The :class:`~rackfem.vehicle.builder.VehicleModel` (indices resolved).
    wheel_rail
        Wheel-rail contact evaluator (:class:`rackfem.contact.force_law.WheelRailContact`).
    mesh
        Pinion-rack mesh evaluator (:class:`rackfem.gear.mesh_force.PinionRackMesh`), or a sequence
        of them, one per pinion of the topology; :attr:`mesh` is pinion 1's, :attr:`meshes` all.
    drive
        The prescribed pinion rotation.
    resistance
        Callable speed (m/s) -> running resistance force (N, >= 0).
    time_step_s
        Time step of the integration.
    excitation
        Track and wheel excitation (:mod:`rackfem.excitation.builder`) or None (a smooth track).
    flex
        The :class:`~rackfem.flex.modal_body.ModalWheelsets` of flexible wheelsets (indices
        resolved; None: rigid). Their elastic contact-point motion enters the contact
        kinematics and the modal forces (:attr:`flex_force`) are written in :meth:`__call__`.
    flex_pinion
        The :class:`~rackfem.flex.modal_body.ModalPinion` of a flexible pinion 1 (None: rigid).
        The elastic displacement of its mesh point is added to the pinion centre position in the
        mesh law, and the modal forces of the mesh force (:attr:`pinion_flex_force`) are written
        in :meth:`__call__`.
    rack_bars
        The :class:`~rackfem.track.rack_bar.RackBars` of a longitudinally compliant rack (indices
        resolved; None: axially rigid).
    callback
        Called as ``callback(mbs, t)`` at the end of every pre-step (the recorder); the attribute
        may be swapped later (the static solve switches it off).
    rail_relaxation_length_m
        ``contact.rail_velocity_relaxation_length_m`` (:meth:`relax_rail_velocity`).
    """

    def __init__(self, *, track, track_ode2, set_track_forces, vehicle: VehicleModel, wheel_rail, mesh, drive: DriveSchedule,
                 resistance, time_step_s: float, excitation=None, flex=None, flex_pinion=None, rack_bars=None, callback=None,
                 rail_relaxation_length_m: float = 0.1):
        self.track = track
        self.track_ode2 = np.asarray(track_ode2, dtype=np.int64)
        self.set_track_forces = set_track_forces
        self.vehicle = vehicle
        self.wheel_rail = wheel_rail
        self.meshes = list(mesh) if isinstance(mesh, (list, tuple)) else [mesh]
        self.mesh = self.meshes[0]
        self.drive = drive
        self.resistance = resistance
        self.h = time_step_s
        lay = vehicle.layout
        topo = vehicle.topology
        self.topology = topo
        if len(self.meshes) != topo.n_pinions:
            raise ValueError(f"{len(self.meshes)} mesh evaluators for {topo.n_pinions} pinions")
        nw, npn = topo.n_wheels, topo.n_pinions
        self.n_wheels, self.n_pinions = nw, npn
        self.carbody_row = topo.carbody_row
        self.wheelset_rows = topo.wheelset_rows
        self.pinion_rows = [int(n) for n in topo.pinion_rows]  # a list: the per-step loop over the pinions
        self.moving_rows = np.ascontiguousarray(topo.moving_rows, dtype=np.int64)  # wheelsets, then pinions
        self.n_wheelsets = len(self.wheelset_rows)
        self.ref_pos = topo.positions_m()
        self.vidx = vehicle.ode2_index[:, None] + np.arange(6)[None, :]
        self.wheel_ws = topo.wheel_wheelset                  # wheelset of each wheel (two consecutive wheels each)
        self.wheel_beam = topo.wheel_rail                    # left rail 0, right rail 1
        self.wheel_lat = lay.wheel_lateral_m                 # nominal contact offset along the axle
        self.rail_lat = lay.rail_crown_lateral_m * np.where(self.wheel_beam == 0, 1.0, -1.0)  # rail head centrelines under the wheels
        self.wheel_side = np.ascontiguousarray(np.where(self.wheel_beam == 0, 1.0, -1.0))  # +1 left, -1 right
        self._no_curvature = np.zeros(nw)                    # the track's yaw rate per unit speed off a curve
        self._curve_yaw_per_m = None                         # its constant on a steady curve and gradient (False: varies)
        self.n_vehicle = 6 * len(vehicle.nodes)
        self.r0 = lay.wheel_radius_m
        self.state = CouplingState.for_topology(topo)
        self.max_displacement_m = 0.5
        self.callback = callback
        self.excitation = excitation
        self.flex = None          # ModalWheelsets (rackfem.flex.modal_body) when the wheelsets are flexible
        self.flex_force = None    # modal forces of the last evaluation (4 m,)
        self.flex_pinion = None   # ModalPinion (rackfem.flex.modal_body) when the pinion is flexible
        self.profile_loads = None  # ProfileLoads (rackfem.simulation.alignment_loads) of a profile with gradient changes
        self.pinion_flex_force = None  # modal forces of the pinion of the last evaluation (m,)
        self.mesh_elastic_m = np.zeros(3)  # elastic displacement of the pinion mesh point
        self.contact_elastic_m = np.zeros((nw, 3))  # elastic displacement of the contact points (reference path)
        self.point_beam = np.concatenate([self.wheel_beam, np.full(npn, 2)])  # the wheels, then the pinions on the rack
        npt = nw + npn
        nm = len(self.moving_rows)
        self._kin = np.empty((8, nw))
        self._wpoly = np.ascontiguousarray(track.weight_polynomials, dtype=float)   # (n_beams, 2, 4, 4)
        self._wscale = np.ascontiguousarray(track.weight_scales, dtype=float)      # (n_beams, 2, 4)
        # buffers: "R5"/"omega5" of the moving bodies (wheelsets, pinions), the "*9" and "*_loc"/"*_wt" of
        # the contact points (wheels, pinions), "vl8" and "Fw" of the wheels (names of the rack car's 8 + 1)
        self._buf = {"R5": np.zeros((nm, 3, 3)), "omega5": np.zeros((nm, 3)), "centre": np.zeros((nw, 3)), "r_c": np.zeros((nw, 3)),
                     "w9": np.zeros(npt), "wd9": np.zeros(npt), "vl8": np.zeros(nw), "w_loc": np.zeros((npt, 4), dtype=np.int64),
                     "v_loc": np.zeros((npt, 4), dtype=np.int64), "w_wt": np.zeros((npt, 4)), "v_wt": np.zeros((npt, 4)),
                     "Fw": np.zeros((nw, 3)), "fz_pts": np.zeros(npt)}
        self._depth_cache = None
        self.rail_vy_raw = np.zeros(nw)       # rail lateral velocity under the wheels (last evaluation)
        self.rail_vy_filtered = np.zeros(nw)  # its low-passed value used in the creepage
        self.rail_relaxation_length_m = rail_relaxation_length_m  # contact.rail_velocity_relaxation_length_m
        self._wr_out = None
        self.vidx = np.ascontiguousarray(self.vidx, dtype=np.int64)
        self.ref_pos = np.ascontiguousarray(self.ref_pos, dtype=float)
        self.wheel_lat = np.ascontiguousarray(self.wheel_lat, dtype=float)
        self.rail_lat = np.ascontiguousarray(self.rail_lat, dtype=float)
        self.point_beam = np.ascontiguousarray(self.point_beam, dtype=np.int64)
        self.spin_indices = [int(i) for i in vehicle.spin_indices]  # pinion spin coordinates (pinion on a wheelset), else -1
        self.spin_index = self.spin_indices[0]     # pinion 1's
        self.rack_bars = None                      # RackBars (rackfem.track.rack_bar) of a longitudinally compliant rack
        self._rack_meshes = [(0, 0, 1.0, 0.0)] * npn  # bars meshing and their shares at the last evaluation, per pinion
        self._rack_active: set = set()             # bars loaded by several pinions at the last step
        self.mesh_torques_n_m = np.zeros(npn)      # mesh torque on each spin coordinate of the last evaluation
        self.mesh_torque_n_m = 0.0                 # pinion 1's
        self.taylor_predictor = False              # solver.contact_predictor = "taylor" (taylor_indices)
        self.rack_entry = None                     # RackEntry (rackfem.simulation.rack_entry) of a run with the rack entry
        self._taylor_idx = None                    # coordinates whose acceleration enters the taylor predictor
        if flex is not None:
            self.attach_flex(flex)
        if flex_pinion is not None:
            self.attach_flex_pinion(flex_pinion)
        if rack_bars is not None:
            self.attach_rack_bars(rack_bars)

    def taylor_indices(self) -> np.ndarray:
        """Coordinates of the mesh side (pinion bodies, spins, rack bars, pinion modes): ``solver.contact_predictor =
        "taylor"`` predicts them to the end of the step, ``q + h q_dot + h^2/2 q_ddot``; all others at ``q + h/2 q_dot``."""
        idx = [np.asarray(self.vidx[r]).ravel() for r in self.pinion_rows]
        spins = np.asarray(self.spin_indices)
        if np.any(spins >= 0):
            idx.append(spins[spins >= 0])
        if self.rack_bars is not None:
            idx.append(np.asarray(self.rack_bars.ode2_index).ravel())
        if self.flex_pinion is not None:
            idx.append(np.asarray(self.flex_pinion.ode2_index).ravel())
        return np.unique(np.concatenate(idx).astype(np.int64))

    def relax_rail_velocity(self, speed_m_per_s: float) -> None:
        """Advance the rail lateral velocity seen by the creep law by one step.

        The lateral creepage uses the wheel's velocity relative to the rail. The rail's part enters
        through a first-order lag of time constant ``L / V`` (``rail_relaxation_length_m`` = L),
        exact for a constant rate over the step, frozen at rest. The lag turns the rail's part into a
        spring ``G a b C22 / L`` in series with the creep damper; it acts explicitly (staggered) on
        the rail's small effective lateral mass (about 13 kg for a 50 kg/m rail at the 5 kHz step
        scale), so L must be long enough for that spring to stay stable at the time step: measured
        at 20 km/h and h = 1e-4 s, no lag diverges, L = 10 mm (the contact length) grows unstable
        within 0.5 s, L = 0.1 m (the default) is stable.
        """
        a = -math.expm1(-self.h * speed_m_per_s / self.rail_relaxation_length_m)
        self.rail_vy_filtered += a * (self.rail_vy_raw - self.rail_vy_filtered)

    def attach_flex(self, flex) -> None:
        """Make the wheelsets flexible: ``flex`` is a :class:`~rackfem.flex.modal_body.ModalWheelsets` (indices resolved)."""
        self.flex = flex
        self._buf["f_flex"] = np.zeros(self.n_wheelsets * flex.n_modes)
        self.contact_elastic_m = np.zeros((self.n_wheels, 3))

    def set_flex_creep_damping(self, mbs) -> None:
        """The linearised creep damping ``G a b C_jj / V_r`` (tread, x and y) of each wheel at its last
        normal load and the running speed ``spin r0``, for the flexible wheelsets' implicit creep damper."""
        wr = self.wheel_rail
        v_r = max(abs(self.flex.spin_rad_per_s) * self.r0, wr.regularisation_velocity_m_s)
        n = np.asarray(self.state.wheel_normal_n, dtype=float)
        n = np.where(n > 0.0, n, max(float(n.max()), 0.0)) ** (2.0 / 3.0)
        c = np.stack([wr._g_ab_c11[0] * n / v_r, wr._g_ab_c22[0] * wr._inv_cos[0] * n / v_r], axis=1)
        self.flex.set_creep_damping(mbs, c)
        log.info("flexible wheelsets: linearised creep damping %.3g (x), %.3g (y) N s/m per wheel in the modal damping",
                 c[:, 0].mean(), c[:, 1].mean())

    def attach_journal_springs(self, mbs) -> None:
        """Name the primary connectors, their bodies and marker lever arms to the flexible wheelsets (two-way coupling)."""
        links = self.topology.links_of("primary")
        pts = self.vehicle.layout.primary_points
        rows = np.array([[ln.lower, ln.upper] for ln in links], dtype=np.int64)
        lever = np.array([[pts[ln.number - 1] - self.ref_pos[ln.lower], pts[ln.number - 1] - self.ref_pos[ln.upper]] for ln in links])
        self.flex.attach_journals(mbs, self.vehicle.primary_connectors, rows, lever)

    def attach_flex_pinion(self, flex_pinion) -> None:
        """Make pinion 1 flexible: a :class:`~rackfem.flex.modal_body.ModalPinion` (indices resolved; one pinion only)."""
        if self.n_pinions != 1:
            raise ValueError("a flexible pinion needs a vehicle with one pinion")
        self.flex_pinion = flex_pinion
        self.pinion_flex_force = np.zeros(flex_pinion.n_modes)
        self.mesh_elastic_m = np.zeros(3)
        self._buf["u_mesh"] = np.zeros(6)

    def attach_rack_bars(self, bars) -> None:
        """Make the rack longitudinally compliant: ``bars`` is a :class:`~rackfem.track.rack_bar.RackBars` (indices resolved)."""
        self.rack_bars = bars

    def _rack_x(self, q, qd, x_p: float, k: int = 0) -> tuple[float, float]:
        """Longitudinal rack displacement and velocity at the mesh of pinion ``k`` (0 for an axially rigid rack)."""
        bars = self.rack_bars
        if bars is None:
            return 0.0, 0.0
        u, ud, i, j, wi, wj = bars.mesh_displacement(q, qd, x_p)
        self._rack_meshes[k] = (i, j, wi, wj)
        return float(u), float(ud)

    def _set_rack_reactions(self, mbs) -> None:
        """The mesh reactions on the rack bars along x: pinion 1 through ``RackBars.set_mesh_reaction``;
        several pinions: their shares summed per bar, the bars loaded at the last step but not now set to 0."""
        bars = self.rack_bars
        st = self.state
        if self.n_pinions == 1:
            bars.set_mesh_reaction(mbs, -st.mesh_fx_n, *self._rack_meshes[0])
            return
        loads: dict[int, float] = {}
        for k, (i, j, wi, wj) in enumerate(self._rack_meshes):
            f = -float(st.pinion_mesh_fx_n[k])
            if i == j:
                loads[i] = loads.get(i, 0.0) + f
            else:
                loads[i] = loads.get(i, 0.0) + wi * f
                loads[j] = loads.get(j, 0.0) + wj * f
        for bar in self._rack_active - loads.keys():
            mbs.SetLoadParameter(bars.loads[bar], "load", 0.0)
        for bar, f in loads.items():
            mbs.SetLoadParameter(bars.loads[bar], "load", f)
        self._rack_active = set(loads)

    def _mesh(self, q, qd, theta, theta_d, x_p, vx_p, dz_p, vz_p, rack_ux, rack_uz, rack_vz, fast=False, rack_vx=0.0, k=0):
        """Mesh force of pinion ``k``; with a flexible pinion its mesh-point displacement shifts the pinion centre.

        The elastic displacement ``u`` of the driving-flank pitch point moves the flank like a
        translation of the pinion (approach ``-(u_x cos a + u_z sin a)``, ``PinionRackMesh``), so
        ``u_x``, ``u_z`` and their rates are added to ``x_p``, ``dz`` and their rates; the modal
        forces ``Phi^T (F_x, 0, F_z)`` of the resulting mesh force are stored (numba kernels if ``fast``).
        """
        fp = self.flex_pinion
        if fp is None:
            return self.meshes[k].evaluate(theta, theta_d, x_p, vx_p, dz_p, vz_p, rack_ux, rack_vx, rack_uz, rack_vz)
        if fast:
            from rackfem.simulation import kernels

            b = self._buf["u_mesh"]
            kernels.pinion_mesh_point(q, qd, int(fp.ode2_index[0]), fp.phi_mesh, b)
            self.mesh_elastic_m = b[:3]
            ux, uz, vx, vz = b.item(0), b.item(2), b.item(3), b.item(5)  # Python floats: the mesh law is scalar code
        else:
            u, ud = fp.mesh_displacement(q, qd)
            self.mesh_elastic_m = u
            ux, uz, vx, vz = u.item(0), u.item(2), ud.item(0), ud.item(2)
        m = self.mesh.evaluate(theta, theta_d, x_p + ux, vx_p + vx, dz_p + uz, vz_p + vz, rack_ux, rack_vx, rack_uz, rack_vz)
        if not fast or not fp.forces_enabled:
            self.pinion_flex_force = fp.modal_forces(m.force_x_N, m.force_z_N)
        else:
            kernels.pinion_modal_forces(fp.phi_mesh, m.force_x_N, m.force_z_N, self.pinion_flex_force)
        return m

    def _entry_mesh(self, q, qd, theta, theta_d, x_p, vx_p, dz_p, vz_p, rack_ux, rack_uz, rack_vz, rack_vx, t):
        """Pinion 1's contact at the rack entry: the mesh force, its vertical load on the track's rack (through the entry
        piece's springs on the piece) and the lift (centre distance above the engaged position; None before the entry)."""
        e = self.rack_entry.contact(q, qd, theta, theta_d, x_p, vx_p, dz_p, vz_p, rack_ux, rack_uz, rack_vz, rack_vx, t)
        if e.region == 0:
            return e.mesh, 0.0, None
        return e.mesh, -e.mesh.force_z_N, self.rack_entry.law.h_w - e.depth_m

    def _pinion_angle(self, q, qd, t: float, carrier_pitch: float, carrier_pitch_rate: float, k: int = 0) -> tuple[float, float]:
        """Angle about +y of pinion ``k`` and its rate, the ``theta`` of the mesh law.

        On a wheelset: the spin coordinate. On the bogie: the prescribed angle plus the carrier
        (bogie) pitch, the pinion body's rotation-vector y component and body-frame rate.
        """
        si = self.spin_indices[k]
        if si >= 0:
            return float(q[si]), float(qd[si])
        return self.drive.angle(t) + float(carrier_pitch), self.drive.omega(t) + float(carrier_pitch_rate)

    def update_drive_line(self, mbs, t_end_of_step: float) -> None:
        """The motor angle and speed of the step in the drive line, and the mesh torque on the spin.

        The spring offset is ``offset_0 - a_m(t)`` (the implicit spring uses it at the end of the
        step), the coordinate loads are ``T_mesh + c w_m`` on the pinion spin and ``-c w_m`` on the
        bogie pitch (the damper acts on the twist rate ``beta_dot + w_m - phi_dot``).
        """
        # a controlled drive (rackfem.simulation.drive.DriveControl) integrates its motor rotor first
        rotor = self.drive.advance(self, mbs, t_end_of_step) if hasattr(self.drive, "advance") else 0.0
        for k, line in enumerate(self.vehicle.pinions):  # every pinion with a drive line, the same motor schedule
            if line.drive_spring < 0:
                continue
            mbs.SetObjectParameter(line.drive_spring, "offset", line.drive_offset0_rad - self.drive.angle(t_end_of_step))
            cw = line.drive_damping_n_m_s_per_rad * self.drive.omega(t_end_of_step)
            mbs.SetLoadParameter(line.drive_loads[0], "load", self.mesh_torques_n_m[k] + cw)
            mbs.SetLoadParameter(line.drive_loads[1], "load", -cw + rotor if rotor else -cw)

    # ------------------------------------------------------------------
    def _beam_points(self, x: np.ndarray):
        """Interpolation weights of the contact points (the wheels on their rails, the pinions on the rack).

        Returns the track-numbering indices (for the load vector) and weights of w (vertical)
        and v (lateral), each (n_points, 4) (9 for the rack car). Same weights as :meth:`TrackModel.shape_functions` (the
        track's table :attr:`~rackfem.track.fe_model.TrackModel.weight_polynomials`, Hermite or
        Timoshenko IIE, evaluated like the numba kernel), without its checks.
        """
        tr = self.track
        le = tr.element_length_m
        s = tr.ring_position_m(x) / le                       # a ring track: the travelled distance modulo its length
        e = np.minimum(s.astype(np.int64), tr.n_elements - 1)
        xi = (s - e)[:, None, None]
        xi2 = xi * xi
        xi3 = xi2 * xi
        c = self._wpoly[self.point_beam]                     # (9, 2, 4, 4)
        wt = self._wscale[self.point_beam] * (((c[..., 0] + c[..., 1] * xi) + c[..., 2] * xi2) + c[..., 3] * xi3)
        d0 = tr.beam_dofs[self.point_beam, e]
        d1 = tr.beam_dofs[self.point_beam, e + 1]
        w_loc = np.concatenate([d0[:, 0:2], d1[:, 0:2]], axis=1)
        v_loc = np.concatenate([d0[:, 2:4], d1[:, 2:4]], axis=1)
        return w_loc, v_loc, np.ascontiguousarray(wt[:, 0]), np.ascontiguousarray(wt[:, 1])

    def evaluate_reference(self, q: np.ndarray, qd: np.ndarray, t: float):
        """Numpy reference of :meth:`evaluate` (same results; about 3x slower).

        Forces for system coordinates ``q`` and velocities ``qd`` at state time ``t``.

        Returns
        -------
        f_vehicle, f_track
            Generalized force vectors of the vehicle force object (global forces, body-frame
            torques) and of the track (consistent nodal loads, track numbering).

        Length: the reference is kept as one straight sequence of the step (kinematics, contacts,
        mesh, suspensions, loads), so that it reads beside the fast path it checks step by step.
        """
        st = self.state
        Q = q[self.vidx]
        Qd = qd[self.vidx]
        pos = self.ref_pos + Q[:, :3]
        vel = Qd[:, :3]
        moving = self.moving_rows                              # the wheelsets, then the pinions
        nw, nws = self.n_wheels, self.n_wheelsets
        R = rotation_matrices(Q[moving, 3:6])                  # (n_moving, 3, 3)
        omega = np.einsum("nij,nj->ni", R, Qd[moving, 3:6])    # global angular velocities
        R_ws, w_ws = R[:nws], omega[:nws]
        p_ws, v_ws = pos[self.wheelset_rows], vel[self.wheelset_rows]
        f_v = np.zeros((len(self.vidx), 6))

        # ---------------- kinematics of the wheels (two per wheelset)
        axle = np.repeat(R_ws[:, :, 1], 2, axis=0)            # (n_wheels, 3) axle direction per wheel
        w8 = np.repeat(w_ws, 2, axis=0)
        p8 = np.repeat(p_ws, 2, axis=0)
        v8 = np.repeat(v_ws, 2, axis=0)
        r_c = axle * self.wheel_lat[:, None]                   # wheelset centre -> wheel centre
        centre = p8 + r_c
        vz_centre = v8[:, 2] + w8[:, 0] * r_c[:, 1] - w8[:, 1] * r_c[:, 0]
        x_pts = np.empty(nw + self.n_pinions)
        x_pts[:nw] = centre[:, 0]
        x_pts[nw:] = pos[self.pinion_rows, 0]
        w_loc, v_loc, w_wt, v_wt = self._beam_points(x_pts)
        w_glob = self.track_ode2[w_loc]
        v_glob = self.track_ode2[v_loc]
        w = (w_wt * q[w_glob]).sum(axis=1)
        wd = (w_wt * qd[w_glob]).sum(axis=1)
        vl = (v_wt[:nw] * q[v_glob[:nw]]).sum(axis=1)
        vld = (v_wt[:nw] * qd[v_glob[:nw]]).sum(axis=1)       # rail lateral velocity under the wheels

        # ---------------- wheel-rail contacts
        kin = self._kin
        kin[0] = centre[:, 2] - self.r0 - w[:nw]
        kin[1] = vz_centre - wd[:nw]
        kin[2] = p8[:, 1] - vl
        kin[3] = v8[:, 1] - self.rail_vy_filtered              # relative to the rail, like kin[2]
        self.rail_vy_raw[:] = vld
        kin[4] = np.arctan2(-axle[:, 0], axle[:, 1])
        kin[5] = w8[:, 2]
        kin[6] = v8[:, 0]
        kin[7] = (w8 * axle).sum(axis=1)
        fl = self.flex
        if fl is not None:                                     # elastic motion of the contact points
            u, ud = fl.contact_displacement(q, qd)
            kin[0] += u[:, 2]
            kin[1] += ud[:, 2]
            kin[2] += u[:, 1]
            if fl.creep_rates_active:
                kin[3] += ud[:, 1]
                kin[6] += ud[:, 0]
            self.contact_elastic_m = u
        # the wheelset's own yaw rate: the global omega_z also holds the spin's part along the rolled axle,
        # Omega a_z, which the surface speed r Omega already carries (left in, it doubles the conicity)
        kin[5] -= kin[7] * axle[:, 2]
        if self.excitation is not None:
            self.excitation.apply_to_contacts(kin, centre[:, 0], t)
        if self.profile_loads is not None and self.profile_loads.curved:  # steady curve (alignment_loads, docs/model.md "Curves")
            self.profile_loads.add_curving_kinematics(kin, centre[:, 0], np.sign(self.wheel_lat))
        out = self.wheel_rail.evaluate_stacked(kin)
        fx, fy, fz = out.creep_force_long_n, out.force_y_n, out.force_z_n          # (2, n_wheels) tread, flange
        # contact points relative to the wheelset centre (track frame); x: the lead where the contact normal
        # meets the axle (kernels.contact_lead_x): the normal force does no work on the spin of a yawed
        # wheelset and the creep forces work on the slip of their creepages (docs/model.md, "Wheel-rail contact")
        py = (self.rail_lat + vl - p8[:, 1])[None, :] + out.contact_lateral_m
        pz = (w[:nw] - p8[:, 2])[None, :] - out.contact_depth_m
        ny = -self.wheel_side * np.sin(out.contact_angle_rad)
        nz = np.cos(out.contact_angle_rad)
        px = axle[:, 0] * (py * nz - pz * ny) / (nz * axle[:, 1] - ny * axle[:, 2])
        Fw = np.empty((nw, 3))
        Fw[:, 0] = fx[0] + fx[1]
        Fw[:, 1] = fy[0] + fy[1]
        Fw[:, 2] = fz[0] + fz[1]
        Tw = np.empty((nw, 3))
        Tw[:, 0] = (py * fz - pz * fy).sum(axis=0)
        Tw[:, 1] = (pz * fx - px * fz).sum(axis=0)
        Tw[:, 2] = (px * fy - py * fx).sum(axis=0)
        F4 = Fw[0::2] + Fw[1::2]
        T4 = Tw[0::2] + Tw[1::2]
        f_v[self.wheelset_rows, 0:3] = F4
        # in a curve the creepages hold the track's yaw rate kappa' v (add_curving_kinematics): the contact yaw
        # moment works on it, so the wheelset's x force gains kappa' T_z (the curve resistance of the creep forces)
        yaw_work = self._track_yaw_per_m(centre[:, 0]) * Tw[:, 2]
        f_v[self.wheelset_rows, 0] += yaw_work[0::2] + yaw_work[1::2]
        f_v[self.wheelset_rows, 3:6] = np.einsum("nji,nj->ni", R_ws, T4)      # body-frame torques (Lie-group nodes)
        st.wheel_normal_n = Fw[:, 2]
        st.wheel_lateral_n = Fw[:, 1]
        st.wheel_longitudinal_n = Fw[:, 0]
        st.wheel_penetration_m = out.penetration_m[0]
        if fl is not None:
            self.flex_force = fl.modal_forces(Fw)
            fl.creep_correction(qd, self.flex_force)  # explicit counterpart of the implicit creep damper

        # ---------------- pinion-rack meshes (rack axially rigid, following the rack's vertical deflection)
        fz_pts = np.empty(nw + self.n_pinions)
        for k, n in enumerate(self.pinion_rows):
            j, pt = nws + k, nw + k                            # its rotation and its contact point
            p_p, v_p = pos[n], vel[n]
            theta, theta_d = self._pinion_angle(q, qd, t, Q[n, 4], omega[j, 1], k)
            rack_ux, rack_uz, rack_vz = 0.0, w[pt], wd[pt]
            if self.excitation is not None:  # tooth errors along x; long-wave geometry lifts the rack with the rails
                rack_ux = self.excitation.rack_tooth_error_m(p_p[0], t)
                gz, gvz = self.excitation.rack_geometry_m(p_p[0], v_p[0], t)
                rack_uz, rack_vz = rack_uz + gz, rack_vz + gvz
            bar_u, bar_v = self._rack_x(q, qd, p_p[0], k)
            if self.rack_entry is not None and k == 0 and self.rack_entry.active(t):  # the rack entry (rackfem.simulation.rack_entry)
                m, fz_rack, lift = self._entry_mesh(q, qd, theta, theta_d, p_p[0], v_p[0], Q[n, 2], v_p[2], rack_ux + bar_u, rack_uz,
                                                    rack_vz, bar_v, t)
            else:
                m = self._mesh(q, qd, theta, theta_d, p_p[0], v_p[0], Q[n, 2], v_p[2], rack_ux + bar_u, rack_uz, rack_vz, rack_vx=bar_v,
                               k=k)
                fz_rack, lift = -m.force_z_N, None
            f_v[n, 0] += m.force_x_N
            f_v[n, 2] += m.force_z_N
            if self.spin_indices[k] < 0:
                f_v[n, 3:6] += R[j, 1, :] * m.torque_N_m           # R^T (0, T, 0)
            self.mesh_torques_n_m[k] = m.torque_N_m
            st.set_mesh(k, m)
            st.pinion_lift_m[k] = Q[n, 2] + (self.mesh_elastic_m[2] if self.flex_pinion is not None else 0.0) - rack_uz
            if lift is not None:
                st.pinion_lift_m[k] = lift
            fz_pts[pt] = fz_rack
        self.mesh_torque_n_m = float(self.mesh_torques_n_m[0])

        # ---------------- running resistance on the car body (opposes motion, smooth at rest)
        cb = self.carbody_row
        vx = vel[cb, 0]
        res = self.resistance(abs(vx)) * math.tanh(vx / 0.05)
        f_v[cb, 0] -= res
        st.resistance_n = res
        if self.rack_entry is not None:  # the adhesion drive's axle torques
            self.rack_entry.add_loads(f_v, t)

        if fl is not None:  # two-way journal coupling: the elastic journal displacement in the primary springs
            fl.add_journal_reactions(q, qd, self.vidx, f_v)

        # ---------------- reactions on the track: consistent nodal loads
        if self.profile_loads is not None:  # local gravity and vertical-curve term (rackfem.simulation.alignment_loads)
            self.profile_loads.add_to(f_v, q, qd, self.vidx, self.ref_pos)

        fz_pts[:nw] = -Fw[:, 2]
        vals = np.concatenate([(w_wt * fz_pts[:, None]).ravel(), (v_wt[:nw] * -Fw[:, 1:2]).ravel()])
        f_t = np.bincount(np.concatenate([w_loc.ravel(), v_loc[:nw].ravel()]), vals, minlength=self.track.n_dofs)
        st.t = t
        return f_v.ravel(), f_t

    def _track_yaw_per_m(self, x_m: np.ndarray) -> np.ndarray:
        """The track's yaw rate per unit speed, ``kappa' = cos(theta)^2 cos(phi) kappa`` (1/m), at the wheels'
        track coordinates ``x_m`` (:meth:`ProfileLoads.track_yaw_rate_rad_per_s`); zeros off a curve."""
        pl = self.profile_loads
        if pl is None or not pl.curved or (not pl.varying and pl.plan_curvature_per_m == 0.0):
            return self._no_curvature
        if self._curve_yaw_per_m is None:  # a steady curve on a constant gradient: one constant (saves 3 interps a step)
            constant = not pl.varying and pl.constant_gradient
            self._curve_yaw_per_m = np.full(len(x_m), float(np.ravel(pl.track_yaw_rate_rad_per_s(x_m[:1], 1.0))[0])) if constant else False
        if self._curve_yaw_per_m is not False:
            return self._curve_yaw_per_m
        return np.ascontiguousarray(np.broadcast_to(pl.track_yaw_rate_rad_per_s(x_m, 1.0), x_m.shape), dtype=float)

    def _depth(self, depth: np.ndarray) -> np.ndarray:
        """The contact depth (2, 1) broadcast to (2, n_wheels), cached (it is a shared constant of the contact).

        A per-step (2, n_wheels) depth (table contact, :mod:`rackfem.contact.table_force_law`) is used as is.
        """
        shape = (2, self.n_wheels)
        if depth.shape == shape:
            return depth
        if self._depth_cache is None or self._depth_cache[0] is not depth:
            self._depth_cache = (depth, np.ascontiguousarray(np.broadcast_to(depth, shape)))
        return self._depth_cache[1]

    def evaluate(self, q: np.ndarray, qd: np.ndarray, t: float):
        """Forces for system coordinates ``q`` and velocities ``qd`` at state time ``t``.

        The geometry and load assembly run in numba kernels
        (:mod:`rackfem.simulation.kernels`); :meth:`evaluate_reference` is the numpy original.

        Returns
        -------
        f_vehicle, f_track
            Generalized force vectors of the vehicle force object (global forces, body-frame
            torques) and of the track (consistent nodal loads, track numbering).
        """
        from rackfem.simulation import kernels

        st = self.state
        b = self._buf
        kernels.pre_contact(q, qd, self.vidx, self.ref_pos, self.wheel_lat, self.r0, self.track_ode2, self.track.beam_dofs,
                            self.point_beam, self.track.element_length_m, self.track.n_elements, self._wpoly,
                            self._wscale, b["R5"], b["omega5"],
                            b["centre"], b["r_c"], self._kin, b["w9"], b["wd9"], b["vl8"], b["w_loc"], b["v_loc"], b["w_wt"],
                            b["v_wt"], self.rail_vy_raw, self.rail_vy_filtered, self.track.is_ring, self.moving_rows)
        fl = self.flex
        if fl is not None:
            kernels.flex_contact(q, qd, fl.ode2_index, fl.phi_contact, fl.creep_rates_active, self._kin)
        # kin[5] is the wheelset's own yaw rate (pre_contact removes the spin's part, see evaluate_reference)
        if self.excitation is not None:
            self.excitation.apply_to_contacts(self._kin, b["centre"][:, 0], t)
        if self.profile_loads is not None and self.profile_loads.curved:  # steady curve (alignment_loads, docs/model.md "Curves")
            self.profile_loads.add_curving_kinematics(self._kin, b["centre"][:, 0], np.sign(self.wheel_lat))
        out = self.wheel_rail.evaluate_fast(self._kin, out=self._wr_out)
        self._wr_out = out
        f_v = np.zeros((len(self.vidx), 6))
        Fw = b["Fw"]
        kernels.wheel_loads(q, self.vidx, self.ref_pos, self.rail_lat, b["R5"], b["w9"], b["vl8"],
                            out.creep_force_long_n, out.force_y_n, out.force_z_n,
                            out.contact_lateral_m, self._depth(out.contact_depth_m), out.contact_angle_rad, self.wheel_side,
                            self._track_yaw_per_m(b["centre"][:, 0]), Fw, f_v, self.moving_rows)
        st.wheel_normal_n = Fw[:, 2].copy()
        st.wheel_lateral_n = Fw[:, 1].copy()
        st.wheel_longitudinal_n = Fw[:, 0].copy()
        st.wheel_penetration_m = out.penetration_m[0]
        if fl is not None:
            if fl.forces_enabled:
                kernels.flex_forces(fl.phi_contact, fl.phi_journal, Fw, fl.journal_force_n, b["f_flex"])
            else:
                b["f_flex"][:] = 0.0
            self.flex_force = b["f_flex"]
            fl.creep_correction(qd, self.flex_force)  # explicit counterpart of the implicit creep damper

        w9, wd9 = b["w9"], b["wd9"]
        nw, nws = self.n_wheels, self.n_wheelsets
        fz_pts = b["fz_pts"]
        for k, n in enumerate(self.pinion_rows):
            i7 = self.vidx[n, 0]
            j, pt = nws + k, nw + k                            # its rotation and its contact point
            theta, theta_d = self._pinion_angle(q, qd, t, q[i7 + 4], b["omega5"][j, 1], k)
            x_p = self.ref_pos[n, 0] + q[i7]
            rack_ux, rack_uz, rack_vz = 0.0, w9[pt], wd9[pt]
            if self.excitation is not None:  # tooth errors along x; long-wave geometry lifts the rack with the rails
                rack_ux = self.excitation.rack_tooth_error_m(x_p, t)
                gz, gvz = self.excitation.rack_geometry_m(x_p, qd[i7], t)
                rack_uz, rack_vz = rack_uz + gz, rack_vz + gvz
            bar_u, bar_v = self._rack_x(q, qd, x_p, k)
            if self.rack_entry is not None and k == 0 and self.rack_entry.active(t):  # the rack entry (rackfem.simulation.rack_entry)
                m, fz_rack, lift = self._entry_mesh(q, qd, theta, theta_d, x_p, qd[i7], q[i7 + 2], qd[i7 + 2], rack_ux + bar_u, rack_uz,
                                                    rack_vz, bar_v, t)
            else:
                m = self._mesh(q, qd, theta, theta_d, x_p, qd[i7], q[i7 + 2], qd[i7 + 2], rack_ux + bar_u, rack_uz, rack_vz, fast=True,
                               rack_vx=bar_v, k=k)
                fz_rack, lift = -m.force_z_N, None
            f_v[n, 0] = m.force_x_N
            f_v[n, 2] = m.force_z_N
            if self.spin_indices[k] < 0:
                f_v[n, 3:6] = b["R5"][j, 1, :] * m.torque_N_m
            self.mesh_torques_n_m[k] = m.torque_N_m
            st.set_mesh(k, m)
            st.pinion_lift_m[k] = q[i7 + 2] + (self.mesh_elastic_m[2] if self.flex_pinion is not None else 0.0) - rack_uz
            if lift is not None:
                st.pinion_lift_m[k] = lift
            fz_pts[pt] = fz_rack
        self.mesh_torque_n_m = float(self.mesh_torques_n_m[0])

        cb = self.carbody_row
        vx = qd[self.vidx[cb, 0]]
        res = self.resistance(abs(vx)) * math.tanh(vx / 0.05)
        f_v[cb, 0] = -res
        st.resistance_n = res
        if self.rack_entry is not None:  # the adhesion drive's axle torques
            self.rack_entry.add_loads(f_v, t)
        if fl is not None:  # two-way journal coupling: the elastic journal displacement in the primary springs
            fl.add_journal_reactions(q, qd, self.vidx, f_v)

        if self.profile_loads is not None:  # local gravity and vertical-curve term (rackfem.simulation.alignment_loads)
            self.profile_loads.add_to(f_v, q, qd, self.vidx, self.ref_pos)

        fz_pts[:nw] = -Fw[:, 2]
        f_t = np.empty(self.track.n_dofs)
        kernels.track_loads(f_t, b["w_loc"], b["w_wt"], b["v_loc"], b["v_wt"], fz_pts, -Fw[:, 1])
        st.t = t
        return f_v.ravel(), f_t

    def __call__(self, mbs, t_end_of_step: float) -> bool:
        """Exudyn pre-step user function; returns False to stop the solver on divergence.

        Exudyn passes the time at the end of the step, while the coordinates are those at its
        start (checked in ``tests/simulation/test_run.py``); the forces are evaluated for the state
        time ``t_end_of_step - h`` (the predictor then looks half a step ahead).
        """
        t = t_end_of_step - self.h
        sd = mbs.systemData
        q = sd.GetODE2Coordinates(copy=False)  # views: read only, never kept beyond this call
        qd = sd.GetODE2Coordinates_t(copy=False)
        if not math.isfinite(q.sum() + qd.sum()):  # a nan or inf anywhere makes the sum non-finite
            self.state.diverged = f"non-finite coordinates at t = {t:.5f} s"
            return False
        Q = q[self.vidx]
        if np.max(np.abs(Q[:, 1:3])) > self.max_displacement_m:
            self.state.diverged = (f"a vehicle body moved more than {self.max_displacement_m} m laterally or vertically "
                                   f"at t = {t:.5f} s")
            return False
        x = self.ref_pos[self.wheelset_rows, 0] + Q[self.wheelset_rows, 0]
        if not self.track.is_ring and (x.min() < 0.0 or x.max() > self.track.length_m):
            self.state.diverged = f"a wheelset left the {self.track.length_m} m track at t = {t:.5f} s"
            return False
        fl = self.flex
        if fl is not None:
            if fl.journal_coupling and not fl.journal_connectors:
                self.attach_journal_springs(mbs)
            if fl.tangential_rates and fl.spin_rad_per_s > 0.0 and not fl.creep_rates_active:
                self.set_flex_creep_damping(mbs)
            fl.read_journal_forces(mbs, self.vehicle.primary_connectors)
        if self.taylor_predictor:  # the forces of the step at predicted coordinates (velocities: the start of the step)
            h = self.h
            i = self._taylor_idx
            if i is None:
                i = self._taylor_idx = self.taylor_indices()
            qp = q + (0.5 * h) * qd  # the half-step predictor of the laws, on the coordinates
            qp[i] += (0.5 * h) * qd[i] + (0.5 * h * h) * sd.GetODE2Coordinates_tt(copy=False)[i]
            q = qp
        if self.rack_entry is not None:  # the engagement and the adhesion torque of the step
            self.rack_entry.advance(self, q, qd, t)
        f_v, f_t = self.evaluate(q, qd, t)
        if self.rack_entry is not None:
            self.rack_entry.set_piece_load(mbs, q, qd)
        if self.profile_loads is not None and self.profile_loads.varying:  # a transition: the suspensions' offsets per step
            self.profile_loads.update_suspension_offsets(mbs, q)
        self.relax_rail_velocity(abs(float(qd[self.vidx[self.carbody_row, 0]])))
        mbs.SetObjectParameter(self.vehicle.force_object, "forceVector", f_v)
        self.update_drive_line(mbs, t_end_of_step)
        if self.rack_bars is not None:  # the mesh reaction on the rack bar(s) along x
            self._set_rack_reactions(mbs)
        if fl is not None:
            mbs.SetObjectParameter(fl.object, "forceVector", self.flex_force)
        if self.flex_pinion is not None:
            mbs.SetObjectParameter(self.flex_pinion.object, "forceVector", self.pinion_flex_force)
        self.set_track_forces(f_t)
        if self.callback is not None:
            self.callback(mbs, t)
        return True
