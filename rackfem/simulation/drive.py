"""The drive and brake as a control input: motor torque, speed controller, emergency brake.

The default (``drive.mode = "prescribed_speed"``) prescribes the motor angle of the drive line
(:class:`~rackfem.simulation.coupling.DriveSchedule`). The other modes free the motor rotor: its
absolute angle ``psi`` (referred to the pinion, about +y) is a state of this module with the
inertia ``J = drive.motor_inertia_kg_m2``, driven by the applied torque ``T_m`` (motor, brake) and
held by the drive-line spring-damper to the pinion spin ``phi``::

    J psi'' = T_m + T_br - T_dl,     T_dl = k (psi - phi - off_0) + c (psi' - phi')

``off_0`` is the static pre-stress of the drive line. The rotor is integrated once per step in
the coupling's pre-step function (backward Euler with the pinion and the bogie frozen over the
step: the drive line and the pinion inertia stay in Exudyn's implicit system, whose spring offset
``off_0 - a`` carries the rotor angle ``a = psi - beta`` relative to the bogie pitch ``beta``, as
in the prescribed mode). The stator reaction ``-(T_m + T_br)`` goes into the bogie: the spring
already puts ``-T_dl`` on it, the rest is the rotor's inertia torque ``-J psi''``.

The brake (``T_br``) is a friction torque between rotor and bogie of capacity ``T_b(t)``: it
opposes the rotor's rotation relative to the bogie, and at rest holds it as long as the torque
needed stays within ``T_b`` (static friction: no reverse rolling; the implicit step solves the
stick/slip condition exactly). The emergency brake ramps ``T_b`` linearly from 0 to
``drive.emergency_brake_torque_n_m`` over ``drive.emergency_brake_ramp_s`` from its trigger (a
time or a travelled distance), while the drive torque at the trigger fades out over the same ramp.

Hand calculation (:func:`brake_hand_calculation`, docs/model.md "Drive and brake control"): along
the direction of travel ``M_eff a = F - G - R`` with the tractive force at the pitch circle
``F = T / r_p``, the gradient force ``G = M g sin(theta)`` and the running resistance ``R``;
``M_eff = M + 4 I_w / r_w^2 + (I_p + J) / r_p^2`` (:func:`effective_mass_kg`).
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass

import numpy as np


log = logging.getLogger(__name__)

GRAVITY_M_PER_S2 = 9.81  # as rackfem.vehicle.builder


def pinion_drive_state(coupling, mbs) -> tuple[float, float, float, float]:
    """The pinion spin ``phi`` and its rate, and the pitch ``beta`` of the pinion's bogie and its rate,
    at the start of the step (rad, rad/s): the ends of the drive line."""
    veh = coupling.vehicle
    sd = mbs.systemData
    q = sd.GetODE2Coordinates(copy=False)
    qd = sd.GetODE2Coordinates_t(copy=False)
    si = veh.spin_index
    pb = int(veh.ode2_index[1 + veh.layout.pinion_bogie_index]) + 4
    return float(q[si]), float(qd[si]), float(q[pb]), float(qd[pb])


def pitch_radius_m(scenario) -> float:
    """Pinion pitch radius ``z p / (2 pi)`` (m)."""
    return scenario.rack.pinion_teeth * scenario.rack.pitch_m / (2.0 * math.pi)


def translating_mass_kg(scenario) -> float:
    """Mass moving with the train: the car's bodies plus the point masses of the Maxwell dampers (kg)."""
    from rackfem.vehicle.builder import MAXWELL_NODE_MASS_KG

    v = scenario.vehicle
    return v.total_mass_kg + (4 * MAXWELL_NODE_MASS_KG if v.secondary_damper_model == "maxwell" else 0.0)


def effective_mass_kg(scenario, free_motor: bool = True) -> float:
    """Translating mass plus the rotating inertias referred to the track (kg).

    ``M_eff = M + 4 I_w / r_w^2 + I_p / r_p^2 (+ J / r_p^2 with a free motor rotor)``: the wheelsets
    roll on the rails, the pinion and the motor (referred to the pinion) on the rack.
    """
    v = scenario.vehicle
    r_p = pitch_radius_m(scenario)
    r_w = scenario.contact.wheel_radius_m
    m = translating_mass_kg(scenario) + 4.0 * v.wheelset_inertia_y_kg_m2 / r_w ** 2 + v.pinion_inertia_y_kg_m2 / r_p ** 2
    if free_motor:
        m += scenario.drive.motor_inertia_kg_m2 / r_p ** 2
    return m


def gradient_force_n(scenario) -> float:
    """``G = M g sin(theta)``: the gravity component against the direction of travel (N; < 0 downhill)."""
    return scenario.vehicle.total_mass_kg * GRAVITY_M_PER_S2 * math.sin(scenario.track.gradient_rad)


def running_resistance_n(scenario, speed_m_per_s: float) -> float:
    """Davis running resistance ``m_t (a + b v) + c v^2`` (N), as the coupling applies it (moving)."""
    v = scenario.vehicle
    sp = abs(speed_m_per_s)
    return v.total_mass_kg / 1000.0 * (v.resistance_a_n_per_t + v.resistance_b_n_s_per_m_t * sp) + v.resistance_c_n_s2_per_m2 * sp * sp


def balance_tractive_force_n(scenario, speed_m_per_s: float) -> float:
    """Tractive force at the pitch circle that keeps the speed constant: ``G + R(v)`` (N)."""
    return gradient_force_n(scenario) + running_resistance_n(scenario, speed_m_per_s)


# ---------------------------------------------------------------------- hand calculation
@dataclass(frozen=True)
class BrakeHandCalculation:
    """Emergency braking from a steady speed, by hand (directions along the travel, SI units).

    Ramp ``0 <= tau <= t_r``: ``F(tau) = (1 - s) F_0 - s F_b`` with ``s = tau / t_r``, so the
    acceleration ``a(tau) = a_0 + (a_1 - a_0) s`` is linear, with ``a_0 = (F_0 - G - R) / M_eff`` and
    ``a_1 = (-F_b - G - R) / M_eff``. Then ``v_r = v_0 + (a_0 + a_1) t_r / 2``,
    ``s_r = v_0 t_r + a_0 t_r^2 / 2 + (a_1 - a_0) t_r^2 / 6``; constant deceleration after it:
    ``t_stop = t_r + v_r / (-a_1)``, ``s_stop = s_r + v_r^2 / (-2 a_1)``. Mean mesh force in the
    constant phase: the rack's force on the pinion along x is
    ``F_x = (M + 4 I_w / r_w^2) a_1 + G + R`` (the pinion and rotor inertias are on the pinion's side
    of the mesh), its normal (line-of-action) force ``|F_x| / cos(alpha)``. Held at rest:
    ``|G| / cos(alpha)`` (the resistance vanishes at rest).
    """

    speed0_m_per_s: float
    ramp_s: float
    effective_mass_kg: float
    gradient_force_n: float
    resistance_n: float
    start_force_n: float
    brake_force_n: float
    deceleration_m_per_s2: float       # -a_1 (> 0 when braking)
    ramp_end_speed_m_per_s: float
    ramp_distance_m: float
    stopping_time_s: float             # from the trigger
    stopping_distance_m: float         # from the trigger
    mesh_force_x_n: float              # constant phase, force of the rack on the pinion along x
    mesh_normal_force_n: float         # constant phase
    holding_mesh_normal_force_n: float

    def as_dict(self) -> dict:
        """The numbers as a plain dict (JSON)."""
        return {k: float(getattr(self, k)) for k in self.__dataclass_fields__}

    def _a(self) -> tuple[float, float]:
        a0 = (self.start_force_n - self.gradient_force_n - self.resistance_n) / self.effective_mass_kg
        return a0, -self.deceleration_m_per_s2

    def speed_at(self, tau_s: float) -> float:
        """Speed (m/s) ``tau_s`` after the trigger (0 after the stop)."""
        a0, a1 = self._a()
        tr, v0 = self.ramp_s, self.speed0_m_per_s
        if tau_s >= self.stopping_time_s:
            return 0.0
        if tau_s <= tr:
            return v0 + a0 * tau_s + (a1 - a0) * tau_s ** 2 / (2.0 * tr)
        return self.ramp_end_speed_m_per_s + a1 * (tau_s - tr)

    def distance_at(self, tau_s: float) -> float:
        """Distance (m) travelled ``tau_s`` after the trigger."""
        a0, a1 = self._a()
        tr, v0 = self.ramp_s, self.speed0_m_per_s
        tau = min(tau_s, self.stopping_time_s)
        if tau <= tr:
            return v0 * tau + 0.5 * a0 * tau ** 2 + (a1 - a0) * tau ** 3 / (6.0 * tr)
        u = tau - tr
        return self.ramp_distance_m + self.ramp_end_speed_m_per_s * u + 0.5 * a1 * u * u


def brake_hand_calculation(scenario, speed0_m_per_s: float, start_force_n: float | None = None) -> BrakeHandCalculation:
    """Deceleration, stopping time and distance and the mesh force of an emergency brake, by hand.

    Parameters
    ----------
    scenario
        Resolved scenario (``drive.emergency_brake_*``, vehicle, gradient, resistance).
    speed0_m_per_s
        Speed at the trigger (> 0).
    start_force_n
        Tractive force at the pitch circle at the trigger (it fades out over the ramp); default
        the balance ``G + R(v_0)`` of a steady run.

    Raises
    ------
    ValueError
        The running resistance depends on speed (``resistance_b``/``resistance_c`` not 0: the closed
        form needs a constant R), or the brake cannot stop the train.
    """
    v = scenario.vehicle
    d = scenario.drive
    if v.resistance_b_n_s_per_m_t != 0.0 or v.resistance_c_n_s2_per_m2 != 0.0:
        raise ValueError("the closed form needs a constant running resistance (resistance_b and resistance_c = 0)")
    r_p = pitch_radius_m(scenario)
    m_eff = effective_mass_kg(scenario, free_motor=True)
    g_f = gradient_force_n(scenario)
    res = running_resistance_n(scenario, speed0_m_per_s)
    f0 = balance_tractive_force_n(scenario, speed0_m_per_s) if start_force_n is None else float(start_force_n)
    fb = d.emergency_brake_torque_n_m / r_p
    a0 = (f0 - g_f - res) / m_eff
    a1 = (-fb - g_f - res) / m_eff
    if a1 >= 0.0:
        raise ValueError(f"the brake force {fb:.0f} N does not stop the train (gradient and resistance {g_f + res:.0f} N)")
    tr = d.emergency_brake_ramp_s
    v0 = float(speed0_m_per_s)
    vr = v0 + 0.5 * (a0 + a1) * tr
    sr = v0 * tr + 0.5 * a0 * tr * tr + (a1 - a0) * tr * tr / 6.0
    if vr > 0.0:
        t_stop = tr + vr / -a1
        s_stop = sr + vr * vr / (-2.0 * a1)
    else:  # stops during the ramp: v(tau) = v0 + a0 tau + (a1 - a0) tau^2 / (2 tr) = 0
        roots = np.roots([(a1 - a0) / (2.0 * tr), a0, v0])
        t_stop = float(min(r.real for r in roots if abs(r.imag) < 1e-12 and r.real > 0))
        s_stop = v0 * t_stop + 0.5 * a0 * t_stop ** 2 + (a1 - a0) * t_stop ** 3 / (6.0 * tr)
    r_w = scenario.contact.wheel_radius_m
    m_trans = translating_mass_kg(scenario) + 4.0 * v.wheelset_inertia_y_kg_m2 / r_w ** 2
    fx = m_trans * a1 + g_f + res
    cos_a = math.cos(math.radians(scenario.rack.pressure_angle_deg))
    return BrakeHandCalculation(v0, tr, m_eff, g_f, res, f0, fb, -a1, vr, sr, t_stop, s_stop, fx, abs(fx) / cos_a, abs(g_f) / cos_a)


# ---------------------------------------------------------------------- tables
@dataclass(frozen=True)
class Table:
    """A piecewise-linear function of time, held constant outside its range."""

    times_s: tuple
    values: tuple

    def __call__(self, t: float) -> float:
        if len(self.times_s) == 1:
            return float(self.values[0])
        return float(np.interp(t, self.times_s, self.values))


# ---------------------------------------------------------------------- the speed controller
class SpeedController:
    """PI speed controller with torque saturation and conditional integration (anti-windup).

    ``T = K_p e + K_i integral(e)``, ``e = v_ref - v``, clipped to ``[-T_brake, T_traction]``; the
    integral is not advanced while the output is saturated in the direction the error pushes.
    Gains from the bandwidth ``w`` and damping ratio ``zeta`` of the loop around the car as one mass
    M_eff: ``K_p = 2 zeta w M_eff r_p``, ``K_i = w^2 M_eff r_p`` (torque per m/s and per m), so the
    closed loop is ``M_eff s^2 + 2 zeta w M_eff s + w^2 M_eff``.
    """

    def __init__(self, kp: float, ki: float, max_traction_n_m: float, max_brake_n_m: float):
        self.kp, self.ki = float(kp), float(ki)
        self.max_traction_n_m, self.max_brake_n_m = float(max_traction_n_m), float(max_brake_n_m)
        self.integral = 0.0

    @classmethod
    def from_scenario(cls, scenario) -> "SpeedController":
        d = scenario.drive
        r_p = pitch_radius_m(scenario)
        m_eff = effective_mass_kg(scenario, free_motor=True)
        w = 2.0 * math.pi * d.speed_controller_bandwidth_hz
        return cls(2.0 * d.speed_controller_damping_ratio * w * m_eff * r_p, w * w * m_eff * r_p, d.max_traction_torque_n_m,
                   d.max_brake_torque_n_m)

    def start(self, torque_n_m: float) -> None:
        """Start the integrator at the output ``torque_n_m`` with zero error (no start transient)."""
        self.integral = torque_n_m / self.ki if self.ki > 0 else 0.0

    def step(self, v_ref: float, v: float, h: float) -> float:
        """The torque of one step of length ``h`` (N m)."""
        e = v_ref - v
        unsat = self.kp * e + self.ki * (self.integral + e * h)
        out = min(self.max_traction_n_m, max(-self.max_brake_n_m, unsat))
        if out == unsat or (unsat > out) != (e > 0):
            self.integral += e * h
        return out


# ---------------------------------------------------------------------- the controlled drive
class DriveControl:
    """A drive with a free motor rotor: torque table, speed controller and/or emergency brake.

    It replaces the :class:`~rackfem.simulation.coupling.DriveSchedule` in the coupling and keeps
    its interface (``t_run_start_s``, ``angle(t)``, ``omega(t)``: the motor angle and speed relative
    to the bogie, referred to the pinion); :meth:`advance` integrates the rotor once per step
    (called by :meth:`TrainTrackCoupling.update_drive_line`). Until the rotor is freed (stage 2 of
    the modes ``torque`` and ``speed_control``; the emergency brake trigger in ``prescribed_speed``)
    the schedule's prescribed motion holds.

    Attributes
    ----------
    torque_n_m
        Torque applied to the rotor at the last step (drive plus brake), referred to the pinion.
    brake_torque_n_m
        Its brake part (friction, opposing the rotor's rotation relative to the bogie).
    brake_capacity_n_m
        The brake's capacity at the last step (the ramp).
    braking, t_brake_s, stopped
        Whether the emergency brake was triggered, when (state time) and whether the rotor is held.
    """

    def __init__(self, scenario, schedule, time_step_s: float):
        d = scenario.drive
        self.schedule = schedule
        self.mode = d.mode
        self.h = float(time_step_s)
        self.r_p = pitch_radius_m(scenario)
        self.J = float(d.motor_inertia_kg_m2)
        scale = self.r_p if d.torque_input == "tractive_force" else 1.0
        self.torque_table = Table(tuple(d.torque_table_times_s), tuple(scale * x for x in d.torque_table_values))
        self.speed_profile = Table(tuple(d.speed_profile_times_s), tuple(x / 3.6 for x in d.speed_profile_kmh))
        self.controller = SpeedController.from_scenario(scenario)
        self.brake_start_s = float(d.emergency_brake_start_s)
        self.brake_start_distance_m = float(d.emergency_brake_start_distance_m)
        self.brake_torque_max_n_m = float(d.emergency_brake_torque_n_m)
        self.brake_ramp_s = float(d.emergency_brake_ramp_s)
        # tangential part of the rack's rated normal tooth force (safety.rack_rated_force_n)
        self.rated_tooth_force_n = float(scenario.safety.rack_rated_force_n * math.cos(math.radians(scenario.rack.pressure_angle_deg)))
        self.max_tooth_force_n = 0.0    # largest tangential mesh force seen (warned once above the rated force)
        self.free = False
        self.started = False
        self.psi = self.psi_dot = 0.0   # absolute rotor angle and rate
        self.a = self.w = 0.0           # rotor angle and rate relative to the bogie (what the drive line sees)
        self.x0 = 0.0
        self.distance_m = 0.0
        self.torque_n_m = 0.0
        self.brake_torque_n_m = 0.0
        self.brake_capacity_n_m = 0.0
        self.braking = False
        self.t_brake_s = math.inf
        self.torque_at_trigger_n_m = 0.0
        self.stopped = False

    # the DriveSchedule interface
    @property
    def t_run_start_s(self) -> float:
        return self.schedule.t_run_start_s

    @t_run_start_s.setter
    def t_run_start_s(self, value: float) -> None:
        self.schedule.t_run_start_s = value

    def angle(self, t: float) -> float:
        """Rotor angle relative to the bogie (rad): prescribed until freed, then the integrated state."""
        return self.a if self.free else self.schedule.angle(t)

    def omega(self, t: float) -> float:
        """Rotor speed relative to the bogie (rad/s)."""
        return self.w if self.free else self.schedule.omega(t)

    def _drive_line_torque(self, veh, k, c, psi, psi_dot, phi, phi_dot) -> float:
        return k * (psi - phi - veh.drive_offset0_rad) + c * (psi_dot - phi_dot)

    def _free_rotor(self, beta, beta_dot, t) -> None:
        self.psi = beta + self.schedule.angle(t)
        self.psi_dot = beta_dot + self.schedule.omega(t)
        self.free = True

    def advance(self, coupling, mbs, t_end_of_step: float) -> float:
        """Integrate the rotor over the step ending at ``t_end_of_step``.

        Returns the extra torque on the bogie pitch (the rotor's inertia torque ``-J psi''``, so
        that the bogie carries the stator reaction ``-(T_m + T_br)``); 0 while prescribed.
        """
        t = t_end_of_step - self.h
        t0 = self.schedule.t_run_start_s
        if t < t0:
            return 0.0
        veh = coupling.vehicle
        phi, phi_dot, beta, beta_dot = pinion_drive_state(coupling, mbs)
        x = float(mbs.systemData.GetODE2Coordinates(copy=False)[coupling.vidx[0, 0]])
        k = veh.drive_stiffness_n_m_per_rad
        c = veh.drive_damping_n_m_s_per_rad
        if not self.started:
            self.started = True
            self.x0 = x
            if self.mode != "prescribed_speed":
                self._free_rotor(beta, beta_dot, t)
                # the integrator starts at the torque the drive line holds (stage 1: gradient and resistance)
                held = self._drive_line_torque(veh, k, c, self.psi, self.psi_dot, phi, phi_dot)
                self.controller.start(held)
                self.torque_n_m = held
        self.distance_m = x - self.x0
        fx = abs(coupling.state.mesh_fx_n)
        if fx > self.max_tooth_force_n:
            if fx > self.rated_tooth_force_n >= self.max_tooth_force_n:
                log.warning("the tooth force %.1f kN at t = %.3f s exceeds the rack's rated force %.1f kN "
                            "(tangential part of safety.rack_rated_force_n)", fx / 1e3, t, self.rated_tooth_force_n / 1e3)
            self.max_tooth_force_n = fx
        tau = t - t0
        if not self.braking and (tau >= self.brake_start_s or self.distance_m >= self.brake_start_distance_m):
            self.braking = True
            self.t_brake_s = t
            if not self.free:
                self._free_rotor(beta, beta_dot, t)
                self.torque_at_trigger_n_m = self._drive_line_torque(veh, k, c, self.psi, self.psi_dot, phi, phi_dot)
            else:
                self.torque_at_trigger_n_m = self.torque_n_m
            log.info("emergency brake at t = %.3f s (%.3f s into stage 2, %.2f m travelled), drive torque %.0f N m", t, tau,
                     self.distance_m, self.torque_at_trigger_n_m)
        if not self.free:
            return 0.0
        h, J = self.h, self.J
        # the applied drive torque
        if self.braking:
            s = 1.0 if self.brake_ramp_s <= 0.0 else min(1.0, (t - self.t_brake_s) / self.brake_ramp_s)
            t_drive = (1.0 - s) * self.torque_at_trigger_n_m
            capacity = s * self.brake_torque_max_n_m
        elif self.mode == "torque":
            t_drive, capacity = self.torque_table(tau), 0.0
        else:  # speed_control: PI on the rotor speed relative to the bogie (the motor's own tachometer)
            t_drive = self.controller.step(self.speed_profile(tau), (self.psi_dot - beta_dot) * self.r_p, h)
            capacity = 0.0
        # backward Euler on the rotor, pinion and bogie frozen over the step (their end values predicted)
        phi_e = phi + h * phi_dot
        A = J / h + k * h + c
        rhs = J * self.psi_dot / h - k * (self.psi - phi_e - veh.drive_offset0_rad) + c * phi_dot + t_drive
        t_brake = 0.0
        if capacity > 0.0:
            need = A * beta_dot - rhs       # brake torque that holds the rotor on the bogie over the step
            if abs(need) <= capacity:
                t_brake = need
            else:
                t_brake = math.copysign(capacity, need)
        om1 = (rhs + t_brake) / A
        self.stopped = capacity > 0.0 and abs(t_brake) < capacity
        extra = -J * (om1 - self.psi_dot) / h
        self.psi += h * om1
        self.psi_dot = om1
        beta_e = beta + h * beta_dot
        self.a = self.psi - beta_e
        self.w = om1 - beta_dot
        self.torque_n_m = t_drive + t_brake
        self.brake_torque_n_m = t_brake
        self.brake_capacity_n_m = capacity
        return extra


def build_drive(scenario, schedule, time_step_s: float):
    """The drive of a run: the prescribed ``schedule`` itself (mode ``prescribed_speed`` without an
    emergency brake: the run is unchanged), else a :class:`DriveControl` around it."""
    d = scenario.drive
    control = DriveControl(scenario, schedule, time_step_s)  # reads every drive parameter
    brake = math.isfinite(d.emergency_brake_start_s) or math.isfinite(d.emergency_brake_start_distance_m)
    if d.mode == "prescribed_speed" and not brake:
        return schedule
    return control


def drive_torque_n_m(coupling, q: np.ndarray, qd: np.ndarray, t: float) -> float:
    """The torque the drive puts on the pinion side at state time ``t`` (N m, about +y).

    A freed rotor: the applied torque (motor plus brake). A prescribed motor on the drive line:
    the drive-line torque ``k (beta + a_m - phi - off_0) + c (beta' + w_m - phi')`` (the prescribed
    rotor has no inertia). The pinion on the bogie: minus the mesh torque.
    """
    drive = coupling.drive
    if isinstance(drive, DriveControl) and drive.free:
        return drive.torque_n_m
    veh = coupling.vehicle
    if veh.drive_spring < 0:
        return -coupling.mesh_torque_n_m
    si = veh.spin_index
    pb = int(veh.ode2_index[1 + veh.layout.pinion_bogie_index]) + 4
    return float(veh.drive_stiffness_n_m_per_rad * (q[pb] + drive.angle(t) - veh.drive_offset0_rad - q[si])
                 + veh.drive_damping_n_m_s_per_rad * (qd[pb] + drive.omega(t) - qd[si]))


def drive_attributes(drive) -> dict:
    """Result-file attributes of the drive: its mode and, with an emergency brake, when it acted."""
    if not isinstance(drive, DriveControl):
        return {"drive_mode": "prescribed_speed"}
    out = {"drive_mode": drive.mode, "emergency_brake_applied": bool(drive.braking),
           "max_tooth_force_n": float(drive.max_tooth_force_n), "rack_rated_tooth_force_n": drive.rated_tooth_force_n}
    if drive.braking:
        out["emergency_brake_time_s"] = float(drive.t_brake_s - drive.t_run_start_s)
        out["drive_torque_at_brake_n_m"] = float(drive.torque_at_trigger_n_m)
        out["emergency_brake_holding"] = bool(drive.stopped)
    return out


def measure_braking(time_s: np.ndarray, speed_m_per_s: np.ndarray, distance_m: np.ndarray, mesh_force_n: np.ndarray,
                    brake_time_s: float, ramp_s: float, margin_s: float = 0.3, drive_torque_n_m: np.ndarray | None = None) -> dict:
    """Deceleration, stop and mean mesh force of a braking record (the signals of a result file).

    The stop is the first sample after the trigger at which the car-body speed reaches 0; the
    constant-deceleration phase is the trigger plus the ramp plus ``margin_s`` up to ``margin_s``
    before the stop (or the end of the record). Deceleration: minus the slope of a straight-line
    fit of the speed over that phase; mesh force: its mean there. Keys missing when the record
    does not reach them (``stop_time_s``, ``stopping_distance_m``: no stop; ``deceleration_m_per_s2``
    and ``mean_mesh_force_n``: under 0.5 s of constant phase). After the stop: the peak-to-peak
    car-body travel (``held_distance_change_m``) and, with ``drive_torque_n_m``, the largest
    |drive torque| from 0.05 s after the stop (``held_max_abs_drive_torque_n_m``: below the brake's
    capacity while the brake holds, equal to it when it slips).
    """
    t = np.asarray(time_s)
    v = np.asarray(speed_m_per_s)
    after = np.nonzero((t >= brake_time_s) & (v <= 0.0))[0]
    i_b = int(np.searchsorted(t, brake_time_s))
    x_b = float(np.interp(brake_time_s, t, distance_m))
    out = {"brake_time_s": float(brake_time_s), "record_end_s": float(t[-1]), "speed_at_end_m_per_s": float(v[-1]),
           "distance_at_end_m": float(distance_m[-1] - x_b)}
    end = float(t[-1])
    if len(after):
        j = int(after[0])
        # linear interpolation of the zero crossing
        t_stop = float(t[j - 1] + (t[j] - t[j - 1]) * v[j - 1] / (v[j - 1] - v[j])) if j > i_b else float(t[j])
        out["stop_time_s"] = t_stop - brake_time_s
        out["stopping_distance_m"] = float(np.interp(t_stop, t, distance_m)) - x_b
        hold = t >= t_stop + 0.5
        if np.any(hold):
            out["held_distance_change_m"] = float(np.ptp(np.asarray(distance_m)[t >= t_stop]))
            out["held_mean_mesh_force_n"] = float(np.mean(np.asarray(mesh_force_n)[hold]))
        if drive_torque_n_m is not None and np.any(t >= t_stop + 0.05):
            out["held_max_abs_drive_torque_n_m"] = float(np.max(np.abs(np.asarray(drive_torque_n_m)[t >= t_stop + 0.05])))
        end = t_stop
    window = (t >= brake_time_s + ramp_s + margin_s) & (t <= end - margin_s)
    if np.count_nonzero(window) > 1 and t[window][-1] - t[window][0] >= 0.5:
        out["deceleration_m_per_s2"] = float(-np.polyfit(t[window], v[window], 1)[0])
        out["mean_mesh_force_n"] = float(np.mean(np.asarray(mesh_force_n)[window]))
        out["constant_phase_s"] = [float(t[window][0]), float(t[window][-1])]
    return out
