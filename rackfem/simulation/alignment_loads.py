"""Gravity and the vertical-curve term along a track profile with gradient changes; steady curves with cant.

The vehicle bodies are built with one gravity vector, that of ``track.gradient_permille``
(:func:`rackfem.vehicle.builder.gravity_vector`), and the track runs straight in the track frame
(x along the slope, z normal to the track plane). With an alignment whose profile changes
gradient (``[[track.alignment]]`` or ``track.alignment_file``, :mod:`rackfem.track.alignment`),
the track frame follows the track: at a body's chainage ``s`` x points along the local slope
``theta(s)``. :class:`ProfileLoads` adds to every rigid vehicle body, per step, the difference
between the local and the built gravity and the normal (centripetal) term of running along the
curved profile::

    dF_x = -m g (sin(theta(s)) - sin(theta_0))
    dF_z = -m g (cos(theta(s)) - cos(theta_0)) - m v_x^2 kappa_n(s)

``theta_0`` the built gradient, ``v_x`` the body's speed along the track, ``kappa_n = z'' /
(1 + z'^2)^(3/2)`` the curvature of the profile along the arc (``z'' = 1 / R_v``, positive in a
sag: the wheels carry more; negative on a crest: they carry less). The body's chainage is the
point ``s`` whose distance along the inclined track from the alignment's first segment
(:meth:`Alignment.track_distance_m`) is the body's track coordinate ``x`` (reference position plus
displacement: the start position plus the travelled distance). The track coordinate ``x = 0`` is
thus the alignment's first segment start.

Curves (docs/model.md, "Curves"): one steady circular curve with cant under the whole run, in
track-following (straightened) coordinates: the bodies carry the lateral and normal components of the
centripetal acceleration and of gravity in the canted track frame (:meth:`ProfileLoads.curve_loads`),
the suspension connectors get the curve's kinematic offsets (:meth:`ProfileLoads.set_suspension_offsets`)
and the contact kinematics the track's yaw rate and the gauge widening
(:meth:`ProfileLoads.add_curving_kinematics`).

Transitions and curve entries (docs/model.md, "Curve transitions"): every body carries the loads of the curvature
and cant at its own chainage, every wheel the track's yaw rate and gauge widening at its own, and the suspension
offsets follow the bodies' chainages per step (:meth:`ProfileLoads.update_suspension_offsets`): the relative
lateral position and yaw of the track between a link's bodies from the clothoid's exact plan positions, and their
relative roll on a cant ramp, the track twist (:meth:`ProfileLoads.suspension_deltas`).

Not modelled (docs/model.md, "Gradient changes"): the vertical-curve geometry between bodies at
different chainages (the chord/versine offsets: the track stays straight in the model, so a car
body spanning a vertical curve sees no versine ``a^2 / (8 R_v)`` between its bogies), the
rotation of the track frame (the bodies' pitch follows the track, its rate ``v kappa_n`` and the
inertia terms ``I d(v kappa_n)/dt`` are left out), the track's own weight change along the
profile; in curves the Coriolis and gyroscopic terms of the track frame's yaw rate.
"""

from __future__ import annotations

import logging
import math

import numpy as np

from rackfem.errors import ScenarioError

log = logging.getLogger(__name__)

__all__ = ["ProfileLoads", "profile_loads_for", "quasi_static_train_forces", "TABLE_STEP_M"]

#: Chainage step (m) of the tables of gradient and vertical curvature: the curvature's steps at the
#: ends of a vertical curve are smeared over this length (linear interpolation).
TABLE_STEP_M = 0.01


class ProfileLoads:
    """Per-step gravity correction and vertical-curve loads on the rigid vehicle bodies.

    Parameters
    ----------
    alignment
        The scenario's :class:`rackfem.track.alignment.Alignment`.
    masses_kg
        Mass of every vehicle body, in the coupling's body-row order.
    built_gradient_rad
        The gradient of the bodies' built gravity vector (``track.gradient_rad``).
    gravity_m_per_s2
        Gravity (the builder's).
    extent_m
        Longest track coordinate ``x`` the tables cover (beyond it the end values hold).
    """

    def __init__(self, alignment, masses_kg: np.ndarray, built_gradient_rad: float, gravity_m_per_s2: float, extent_m: float):
        self.alignment = alignment
        self.masses_kg = np.asarray(masses_kg, dtype=float)
        self.g = float(gravity_m_per_s2)
        self.sin0, self.cos0 = math.sin(built_gradient_rad), math.cos(built_gradient_rad)
        s0 = alignment.start_m
        s = s0 + np.arange(-10.0, extent_m + 10.0 + TABLE_STEP_M, TABLE_STEP_M)
        self._s = s
        self._x = alignment.track_distance_m(s)  # increasing: distance along the inclined track
        theta = alignment.gradient_rad(s)
        zp = np.tan(theta)
        self._sin = np.sin(theta)
        self._cos = np.cos(theta)
        self._kappa = alignment.vertical_curvature_per_m(s) / (1.0 + zp * zp) ** 1.5
        self.constant_gradient = bool(np.ptp(self._cos) == 0.0)  # one gradient under the whole run
        self.last_chainage_m = np.zeros(len(self.masses_kg))
        # the plan (docs/model.md, "Curves"): one steady curve under the run (checked by profile_loads_for)
        self.plan_curvature_per_m = float(alignment.curvature_per_m(s0))
        phi = float(alignment.cant_angle_rad(s0))
        self.sin_phi, self.cos_phi = math.sin(phi), math.cos(phi)
        self.gauge_widening_m = float(alignment.gauge_widening_m(s0))
        self.curved = self.plan_curvature_per_m != 0.0 or phi != 0.0 or self.gauge_widening_m != 0.0
        # transitions and curve entries (docs/model.md, "Curve transitions"): the plan along the tables, each body and
        # wheel at its own chainage; a plan constant over the tables keeps the steady curve's constants above
        kp, ph, wd = alignment.curvature_per_m(s), alignment.cant_angle_rad(s), alignment.gauge_widening_m(s)
        self.varying = bool(np.ptp(kp) > 0.0 or np.ptp(ph) > 0.0 or np.ptp(wd) > 0.0)
        self._connectors: list = []
        if self.varying:
            self.curved = True
            self._kp, self._sphi, self._cphi, self._wd = kp, np.sin(ph), np.cos(ph), wd
            self._phi = ph
            self._psi = alignment.heading_rad(s)
            self._px, self._py = alignment.position_m(s)

    def chainage_m(self, x_m: np.ndarray) -> np.ndarray:
        """Chainage of the track coordinates ``x_m`` (distance along the slope from the first segment)."""
        return np.interp(x_m, self._x, self._s)

    def local(self, x_m: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``sin(theta)``, ``cos(theta)`` and the arc curvature ``kappa_n`` (1/m) at track coordinates ``x_m``."""
        return (np.interp(x_m, self._x, self._sin), np.interp(x_m, self._x, self._cos), np.interp(x_m, self._x, self._kappa))

    def loads(self, x_m: np.ndarray, vx_m_per_s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``dF_x``, ``dF_z`` (N) of the bodies at track coordinates ``x_m`` with speeds ``vx_m_per_s``."""
        sn, cs, kap = self.local(x_m)
        m = self.masses_kg
        return -m * self.g * (sn - self.sin0), -m * (self.g * (cs - self.cos0) + vx_m_per_s * vx_m_per_s * kap)

    def curve_loads(self, x_m: np.ndarray, vx_m_per_s: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``dF_x``, ``dF_y``, ``dF_z`` (N) with the steady curve (module docstring, "Curves")::

            dF_y = m (g cos(theta) sin(phi) - v_h^2 kappa cos(phi))
            dF_z = -m g (cos(theta) cos(phi) - cos(theta_0)) - m v_h^2 kappa sin(phi) - m v_x^2 kappa_n

        ``v_h = v_x cos(theta)`` the horizontal speed, ``kappa`` the plan curvature, ``phi`` the cant angle.
        """
        sn, cs, kap = self.local(x_m)
        m = self.masses_kg
        vh = vx_m_per_s * cs
        k, sphi, cphi = self.plan(x_m)
        cen = vh * vh * k
        fy = m * (self.g * cs * sphi - cen * cphi)
        fz = -m * (self.g * (cs * cphi - self.cos0) + vx_m_per_s * vx_m_per_s * kap + cen * sphi)
        return -m * self.g * (sn - self.sin0), fy, fz

    def plan(self, x_m: np.ndarray):
        """Plan curvature ``kappa`` (1/m), ``sin(phi)`` and ``cos(phi)`` of the cant angle at track coordinates ``x_m``
        (constants on a steady curve, arrays along a transition)."""
        if not self.varying:
            return self.plan_curvature_per_m, self.sin_phi, self.cos_phi
        return (np.interp(x_m, self._x, self._kp), np.interp(x_m, self._x, self._sphi), np.interp(x_m, self._x, self._cphi))

    def add_to(self, f_v: np.ndarray, q: np.ndarray, qd: np.ndarray, vidx: np.ndarray, ref_pos: np.ndarray) -> None:
        """Add the loads to the coupling's body force rows ``f_v`` (n_bodies, 6) for coordinates ``q``, ``qd``."""
        ix = vidx[:, 0]
        x = ref_pos[:, 0] + q[ix]
        if self.curved:
            fx, fy, fz = self.curve_loads(x, qd[ix])
            f_v[:, 1] += fy
        else:
            fx, fz = self.loads(x, qd[ix])
        f_v[:, 0] += fx
        f_v[:, 2] += fz

    def lateral_acceleration_m_per_s2(self, x_m: np.ndarray, vx_m_per_s: np.ndarray) -> np.ndarray:
        """The curve's uncompensated lateral acceleration in the canted track plane at track coordinates ``x_m``:
        ``v_h^2 kappa cos(phi) - g cos(theta) sin(phi)`` (m/s^2, positive to the left; the acceleration a body
        following the track feels beside its own motion in the straightened coordinates)."""
        _, cs, _ = self.local(x_m)
        vh = vx_m_per_s * cs
        k, sphi, cphi = self.plan(x_m)
        return vh * vh * k * cphi - self.g * cs * sphi

    def track_yaw_rate_rad_per_s(self, x_m: np.ndarray, vx_m_per_s: np.ndarray) -> np.ndarray:
        """Yaw rate of the track frame about its normal at track coordinates ``x_m`` for speeds ``vx_m_per_s``:
        ``v_x cos(theta)^2 cos(phi) kappa`` (the heading rate ``v_h kappa`` about the vertical, resolved on the
        normal of the inclined, canted track)."""
        _, cs, _ = self.local(x_m)
        k, _, cphi = self.plan(x_m)
        return vx_m_per_s * cs * cs * cphi * k

    def add_curving_kinematics(self, kin: np.ndarray, x_m: np.ndarray, sides: np.ndarray) -> None:
        """The steady curve in the wheel-rail contact kinematics ``kin`` (8, n_wheels), rows of
        ``WheelRailContact.KINEMATICS_ROWS``, wheels at track coordinates ``x_m``, side ``sides`` (+1 left).

        The wheelset's yaw rate gains the track's (:meth:`track_yaw_rate_rad_per_s`): in the contact it makes
        the longitudinal creepage ``+- b kappa`` of the inner / outer wheel (the rails' path lengths differ)
        and the spin's yaw part. A gauge widening ``w`` moves each rail out by ``w / 2``: the wheel's lateral
        displacement relative to its rail changes by ``-side w / 2``.

        The yaw rate row is already the wheelset's own yaw rate: the coupling removes the spin's part
        along the rolled axle, ``Omega a_z``, for every run (docs/model.md, "Curves").
        """
        if self.varying:  # each wheel at its own chainage
            kin[5] += self.track_yaw_rate_rad_per_s(x_m, kin[6])
            kin[2] -= sides * (0.5 * np.interp(x_m, self._x, self._wd))
            return
        if self.plan_curvature_per_m != 0.0:
            kin[5] += self.track_yaw_rate_rad_per_s(x_m, kin[6])
        if self.gauge_widening_m != 0.0:
            kin[2] -= sides * (0.5 * self.gauge_widening_m)

    def set_suspension_offsets(self, mbs, vehicle) -> None:
        """Add the curve's kinematic offsets to the suspension connectors (CartesianSpringDamper, global frame).

        A link from the lower body (marker 0) to the upper one (marker 1): in the upper body's frame (the
        tangent at its chainage) a lower body that follows the curved track sits at the lateral versine
        ``kappa x^2 / 2`` and is yawed by ``alpha = kappa x`` (``x`` the distance of the lower body's centre
        from the upper one's along the track). Its connector point ``(d_x, d_y)`` from its centre is thus
        displaced by ``delta = (-alpha d_y, kappa x^2 / 2 + alpha d_x, 0)``, and ``offset += delta`` makes
        ``f = k (p1 - p0 - offset)`` the force of the real, curved geometry. Primary springs, secondary
        springs and the traction rods (its x stiffness sees ``-alpha d_y = 0``: the rod is on the centre line);
        the Maxwell chains of the secondary dampers carry no steady force and keep their offsets.
        """
        if self.varying:
            self._collect_connectors(mbs, vehicle)
            self.place_on_chords(mbs, vehicle)
            return
        k = self.plan_curvature_per_m
        if k == 0.0:
            return
        topo = vehicle.topology
        ref = topo.positions_m()
        layout = vehicle.layout
        groups = (("primary", vehicle.primary_connectors, layout.primary_points),
                  ("secondary", vehicle.secondary_connectors, layout.secondary_points))
        for kind, connectors, points in groups:
            for i, (link, conn) in enumerate(zip(topo.links_of(kind), connectors)):
                x = ref[link.lower, 0] - ref[link.upper, 0]
                d = np.asarray(points[link.number - 1 if kind == "primary" else i], dtype=float) - ref[link.lower]
                alpha = k * x
                off = np.array(mbs.GetObjectParameter(conn, "offset"), dtype=float)
                off += np.array([-alpha * d[1], 0.5 * k * x * x + alpha * d[0], 0.0])
                mbs.SetObjectParameter(conn, "offset", list(off))
        log.info("curve: R = %.1f m, suspension offsets set (versine of the car body's bogies %.4f m)", 1.0 / k,
                 0.5 * k * max((ref[link.lower, 0] - ref[link.upper, 0]) ** 2 for link in topo.links_of("secondary")))
        self.place_on_chords(mbs, vehicle)

    def place_on_chords(self, mbs, vehicle) -> None:
        """Start every sprung body at its chord position: the lateral displacement (relative to the track at its
        own chainage) at which its suspension springs carry no lateral force when its lower bodies follow the
        track, ``y_U = mean over its links (y_L + kappa x^2 / 2)``, bottom-up (wheelsets at 0; a bogie at the
        versine of its wheelsets, ``kappa (w / 2)^2 / 2``; the car body at its bogies' plus theirs); a pinion
        moves with its carrier, a secondary damper's point (:func:`rackfem.vehicle.builder.add_maxwell_damper`) with the
        body of its bush. In tight curves these are large (R = 60 m: 12 mm for the bogies, 0.42 m for the
        car body over its 14 m bogie spacing), far beyond the static Newton's 2 mm step limit
        (:mod:`rackfem.simulation.statics`) and, from the straight start, a lateral swing of the car body that
        the dynamic settle cannot damp out. Initial and current configuration (the model is assembled)."""
        import exudyn as exu

        k = self.plan_curvature_per_m
        topo = vehicle.topology
        ref = topo.positions_m()
        y = np.zeros(len(topo.bodies))
        for kind in ("primary", "secondary"):
            links = topo.links_of(kind)
            for upper in sorted({link.upper for link in links}):
                mine = [link for link in links if link.upper == upper]
                if self.varying:  # the lower bodies' lateral positions in the upper body's tangent frame
                    rel = [float(self.relative_geometry(np.array([ref[link.lower, 0]]), np.array([ref[upper, 0]]))[0][0])
                           for link in mine]
                else:
                    rel = [0.5 * k * (ref[link.lower, 0] - ref[upper, 0]) ** 2 for link in mine]
                y[upper] = float(np.mean([y[link.lower] + r for link, r in zip(mine, rel)]))
        for p in topo.pinions:
            y[p.body] = y[p.carrier]
        sd = mbs.systemData
        idx = list(vehicle.ode2_index + 1)  # the lateral coordinate of every body's node
        dy = list(y)
        for link, node in zip(topo.links_of("secondary"), vehicle.damper_nodes):  # a damper's point: on its bush's body
            idx.append(mbs.GetNodeODE2Index(node) + 1)
            dy.append(y[link.upper])
        for config in (exu.ConfigurationType.Initial, exu.ConfigurationType.Current):
            q = np.array(sd.GetODE2Coordinates(config))
            q[idx] += dy
            sd.SetODE2Coordinates(q, config)
        log.info("curve: bodies started on their chords, lateral %s mm", np.array2string(1e3 * y, precision=1))

    #: the twist (the relative roll of the bodies on a cant ramp) in the suspension offsets; False only to isolate it in tests
    TWIST = True

    def relative_geometry(self, x_lower_m: np.ndarray, x_upper_m: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The track at the lower bodies' track coordinates seen from the upper bodies' (its tangent frame at its chainage):
        the lateral position ``y_rel`` of the lower body's track point (m, exact plan geometry: the clothoid
        positions), the relative yaw ``alpha = psi_L - psi_U`` and the relative roll ``rho = -(phi_L - phi_U)`` (rad;
        a cant angle ``phi`` signed with the curve lowers the track's left side for a left curve: a roll of ``-phi``
        about x, about the track centre line at the rails' top)."""
        sl, su = self.chainage_m(x_lower_m), self.chainage_m(x_upper_m)
        s = self._s
        psi_u = np.interp(su, s, self._psi)
        dx = np.interp(sl, s, self._px) - np.interp(su, s, self._px)
        dy = np.interp(sl, s, self._py) - np.interp(su, s, self._py)
        y_rel = -np.sin(psi_u) * dx + np.cos(psi_u) * dy
        alpha = np.interp(sl, s, self._psi) - psi_u
        rho = -(np.interp(sl, s, self._phi) - np.interp(su, s, self._phi))
        return y_rel, alpha, rho

    def _collect_connectors(self, mbs, vehicle) -> None:
        """The primary and secondary connectors with their bodies, lever arms and built offsets (transitions)."""
        topo = vehicle.topology
        ref = topo.positions_m()
        layout = vehicle.layout
        rows = []
        for kind, connectors, points in (("primary", vehicle.primary_connectors, layout.primary_points),
                                         ("secondary", vehicle.secondary_connectors, layout.secondary_points)):
            for i, (link, conn) in enumerate(zip(topo.links_of(kind), connectors)):
                d = np.asarray(points[link.number - 1 if kind == "primary" else i], dtype=float) - ref[link.lower]
                rows.append((conn, link.lower, link.upper, d, np.array(mbs.GetObjectParameter(conn, "offset"), dtype=float)))
        self._connectors = rows
        self._conn_lower = np.array([r[1] for r in rows], dtype=np.int64)
        self._conn_upper = np.array([r[2] for r in rows], dtype=np.int64)
        self._conn_d = np.array([r[3] for r in rows])
        self._conn_base = np.array([r[4] for r in rows])
        self._conn_pz = self._conn_d[:, 2] + ref[self._conn_lower, 2]  # the points' heights above the rails' top
        self._ref_x = ref[:, 0]
        self.update_suspension_offsets(mbs, None, vehicle.ode2_index)

    def suspension_deltas(self, x_m: np.ndarray) -> np.ndarray:
        """The curve's offsets (n_connectors, 3) of the collected connectors for the bodies' track coordinates ``x_m``:
        the lower body's connector point ``d`` (from its centre; at the height ``p_z`` above the rails' top) moved by
        the track's relative geometry (:meth:`relative_geometry`): the yaw about the lower body's centre on the track
        centre line, the roll about the lower track's centre line at the rails' top,
        ``delta = (-alpha d_y, y_rel + alpha d_x - rho p_z, rho d_y)`` (small angles); on a steady curve it is :meth:`set_suspension_offsets`' ``(-alpha d_y, kappa x^2 / 2 +
        alpha d_x, 0)``. The roll term is the track twist: on a cant ramp the wheelsets of a bogie roll against
        its frame and the bogies against the car body, which loads and unloads the wheels."""
        y_rel, alpha, rho = self.relative_geometry(x_m[self._conn_lower], x_m[self._conn_upper])
        if not self.TWIST:
            rho = np.zeros_like(rho)
        d = self._conn_d
        return np.column_stack([-alpha * d[:, 1], y_rel + alpha * d[:, 0] - rho * self._conn_pz, rho * d[:, 1]])

    def update_suspension_offsets(self, mbs, q: np.ndarray | None, ode2_index: np.ndarray | None = None) -> None:
        """Per step along a transition: the connectors' offsets (built plus :meth:`suspension_deltas`) for the bodies'
        chainages at the coordinates ``q`` (None: the reference positions). Nothing on a straight or steady plan."""
        if not self._connectors:
            return
        if ode2_index is not None:
            self._ode2_x = np.asarray(ode2_index, dtype=np.int64)
        x = self._ref_x if q is None else self._ref_x + q[self._ode2_x]
        off = self._conn_base + self.suspension_deltas(x)
        for (conn, *_), o in zip(self._connectors, off):
            mbs.SetObjectParameter(conn, "offset", o.tolist())


def profile_loads_for(scenario, topology, extent_m: float) -> ProfileLoads | None:
    """The :class:`ProfileLoads` of a scenario, or None when its profile is the constant ``track.gradient_permille``
    (the default: the built gravity is then exact and nothing is added, bit-identical to a run without alignment).

    Raises
    ------
    ScenarioError
        The train's start position is not on ``track.gradient_permille`` (stage 1, the static
        balance and the running resistance use that gradient), or a flexible wheelset or pinion
        (their modal bodies keep the built gravity).
    """
    from rackfem.track.alignment import alignment_from_scenario
    from rackfem.vehicle.builder import GRAVITY_M_PER_S2

    t = scenario.track
    if not t.alignment and not t.alignment_file:
        return None
    alignment = alignment_from_scenario(scenario, scenario.file)
    g0 = t.gradient_permille
    grads = {seg.gradient_start_permille for seg in alignment.profile} | {seg.gradient_end_permille for seg in alignment.profile}
    straight = all(seg.curvature_start_per_m == seg.curvature_end_per_m == 0.0 and seg.cant_start_m == seg.cant_end_m == 0.0
                   and seg.widening_start_m == seg.widening_end_m == 0.0 for seg in alignment.plan)
    if (not grads or grads == {g0}) and straight:
        return None
    key = "track.alignment_file" if t.alignment_file else "track.alignment"
    what = "a profile with gradient changes" if straight else "a curved or canted plan"
    if scenario.flex.wheelsets == "flexible" or scenario.flex.pinion == "flexible":
        raise ScenarioError(f"{what} needs rigid wheelsets and pinion (flex.wheelsets, flex.pinion = "
                            "'rigid'): the modal bodies keep the gravity of track.gradient_permille", scenario.file, key)
    loads = ProfileLoads(alignment, np.array([b.mass_kg for b in topology.bodies]), t.gradient_rad, GRAVITY_M_PER_S2, extent_m)
    x = topology.positions_m()[:, 0]
    if not straight and loads.varying:  # transitions, curve entries: each body at its own chainage
        log.info("plan changing along the run: curvature %.6g to %.6g 1/m, cant angle %.5f to %.5f rad",
                 float(loads._kp.min()), float(loads._kp.max()), float(loads._phi.min()), float(loads._phi.max()))
    elif not straight:
        log.info("steady curve: kappa = %.6g 1/m, cant angle %.5f rad, gauge widening %.4f m",
                 loads.plan_curvature_per_m, math.asin(loads.sin_phi), loads.gauge_widening_m)
    sn, _, kap = loads.local(x)
    s = loads.chainage_m(x)
    if np.max(np.abs(sn - math.sin(t.gradient_rad))) > 1e-9:
        raise ScenarioError(f"the train must start on track.gradient_permille = {g0:g} per mille (stage 1 and the running "
                            f"resistance use it), but the profile gives {1000 * math.tan(math.asin(float(sn[np.argmax(np.abs(sn - math.sin(t.gradient_rad)))]))):.4g} "
                            f"per mille under the train (chainage {s.min():.2f} to {s.max():.2f} m); move study.start_position_m "
                            f"or the first gradient change", scenario.file, key)
    if grads:
        log.info("profile loads: gradient %s to %s per mille along the run, built gravity at %g per mille", min(grads), max(grads), g0)
    return loads


def quasi_static_train_forces(scenario, time_s: np.ndarray, speed_m_per_s: np.ndarray) -> dict[str, np.ndarray]:
    """The quasi-static forces of a run over the scenario's profile, from the recorded speed.

    Every body at its chainage ``s_i(t)`` (reference position plus the distance travelled, the
    trapezoidal integral of ``speed_m_per_s`` over ``time_s`` from the start of the running stage)::

        F_n = (sum_i m_i g sin(theta(s_i)) + R(v)) / cos(alpha)       normal tooth force (all pinions)
        N   = sum_i m_i (g cos(theta(s_i)) + v^2 kappa_n(s_i))         wheel normal forces + mesh F_z

    Returns
    -------
    dict
        ``travel_m``, ``mesh_normal_force_n`` (F_n), ``normal_load_n`` (N), ``gradient_permille``
        (the mass-weighted mean ``1000 tan(asin(sum m_i sin(theta_i) / M))`` under the train) and
        ``pinion_gradient_permille`` (under pinion 1). A constant profile gives the constant-gradient values.
    """
    from rackfem.vehicle.builder import GRAVITY_M_PER_S2
    from rackfem.vehicle.topology import VehicleTopology

    topo = VehicleTopology.from_scenario(scenario)
    t = np.asarray(time_s, dtype=float)
    v = np.asarray(speed_m_per_s, dtype=float)
    travel = np.concatenate([[0.0], np.cumsum(0.5 * (v[1:] + v[:-1]) * np.diff(t))])
    x = topo.positions_m()[:, 0][None, :] + travel[:, None]
    m = np.array([b.mass_kg for b in topo.bodies])
    loads = profile_loads_for(scenario, topo, float(travel[-1]) + float(np.max(x[0])) + 20.0)
    if loads is None:
        th = scenario.track.gradient_rad
        sn, cs, kap = np.full(x.shape, math.sin(th)), np.full(x.shape, math.cos(th)), np.zeros(x.shape)
    else:
        sn, cs, kap = loads.local(x)
    veh = scenario.vehicle
    g = GRAVITY_M_PER_S2
    res = m.sum() / 1000.0 * (veh.resistance_a_n_per_t + veh.resistance_b_n_s_per_m_t * np.abs(v)) + veh.resistance_c_n_s2_per_m2 * v * v
    alpha = math.radians(scenario.rack.pressure_angle_deg)
    mean_sin = (m * sn).sum(axis=1) / m.sum()
    pin = topo.pinion_rows[0]
    return {"travel_m": travel, "mesh_normal_force_n": (g * (m * sn).sum(axis=1) + res) / math.cos(alpha),
            "normal_load_n": (m * (g * cs + v[:, None] ** 2 * kap)).sum(axis=1),
            "gradient_permille": 1000.0 * np.tan(np.arcsin(mean_sin)),
            "pinion_gradient_permille": 1000.0 * sn[:, pin] / cs[:, pin]}
