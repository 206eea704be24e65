"""Numba-compiled parts of the per-step coupling (the Python/numpy version costs ~0.3 ms/step).

Both kernels work on plain float64/int64 arrays and fill preallocated outputs; their results
equal the reference numpy expressions in :mod:`rackfem.simulation.coupling` to round-off
(``tests/simulation/test_run.py``).
"""

from __future__ import annotations

import math

import numpy as np

from rackfem._numba import njit_cached


@njit_cached
def rotation_matrix(vx: float, vy: float, vz: float, out: np.ndarray) -> None:
    """Rodrigues formula for one rotation vector (series below phi = 1e-4)."""
    phi2 = vx * vx + vy * vy + vz * vz
    phi = math.sqrt(phi2)
    if phi < 1e-4:
        a = 1.0 - phi2 / 6.0
        b = 0.5 - phi2 / 24.0
    else:
        a = math.sin(phi) / phi
        b = (1.0 - math.cos(phi)) / phi2
    c = 1.0 - b * phi2
    out[0, 0] = c + b * vx * vx
    out[1, 1] = c + b * vy * vy
    out[2, 2] = c + b * vz * vz
    out[0, 1] = b * vx * vy - a * vz
    out[1, 0] = b * vx * vy + a * vz
    out[0, 2] = b * vx * vz + a * vy
    out[2, 0] = b * vx * vz - a * vy
    out[1, 2] = b * vy * vz - a * vx
    out[2, 1] = b * vy * vz + a * vx


@njit_cached
def pre_contact(q, qd, vidx, ref_pos, wheel_lat, r0, track_ode2, beam_dofs, point_beam, le, n_el, wpoly, wscale,
                R5, omega5, centre, r_c, kin, w9, wd9, vl8, w_loc, v_loc, w_wt, v_wt, vd8, vy_rail, ring, moving):
    """Kinematics of the wheels and the pinion points, and the rail/rack state under them.

    ``moving`` holds the rows (of ``vidx`` / ``ref_pos``) of the wheelsets, then of the pinions
    (:attr:`VehicleTopology.moving_rows`); wheel p belongs to wheelset ``p // 2``; the points are
    the wheels, then the pinions (the rack car: 8 wheels, 4 wheelsets, 1 pinion, 9 points).
    Fills: ``R5`` (n_moving, 3, 3) rotation matrices of the wheelsets and the pinions, ``omega5``
    their global angular velocities, ``centre`` / ``r_c`` (n_wheels, 3) wheel centres and their offsets
    from the wheelset centre, ``kin`` (8, 8) the contact kinematics rows of
    ``WheelRailContact.KINEMATICS_ROWS`` (lateral displacement and velocity relative to the rail
    under the wheel, the velocity relative to ``vy_rail`` (8,), the rail lateral velocity as the
    creep law sees it, see :class:`~rackfem.simulation.coupling.TrainTrackCoupling`), ``w9``/``wd9``
    rail (rack) vertical displacement and velocity under the points, ``vl8`` / ``vd8`` rail lateral
    displacement / velocity under the wheels, and the element indices (track numbering) and
    interpolation weights of w and v.

    ``wpoly`` (n_beams, 2, 4, 4) and ``wscale`` (n_beams, 2, 4) are the track's weight table
    (``TrackModel.weight_polynomials`` / ``weight_scales``: Hermite or Timoshenko IIE); a weight
    is ``scale * (((c0 + c1 xi) + c2 xi^2) + c3 xi^3)``, the same expression as the numpy paths.
    ``ring`` (a ring track, ``TrackModel.is_ring``): the points act at their travelled distance
    modulo the track length (``beam_dofs`` has ``n_el + 1`` nodes per beam, the last one is the first).
    """
    n_w = kin.shape[1]
    n_pts = w_wt.shape[0]
    n_ws = moving.shape[0] - (n_pts - n_w)
    for j in range(moving.shape[0]):
        n = moving[j]
        i0 = vidx[n, 0]
        rotation_matrix(q[i0 + 3], q[i0 + 4], q[i0 + 5], R5[j])
        for a in range(3):
            omega5[j, a] = R5[j, a, 0] * qd[i0 + 3] + R5[j, a, 1] * qd[i0 + 4] + R5[j, a, 2] * qd[i0 + 5]
    # interpolation weights of the points
    for p in range(n_pts):
        if p < n_w:
            ws = p // 2
            i0 = vidx[moving[ws], 0]
            for a in range(3):
                r_c[p, a] = R5[ws, a, 1] * wheel_lat[p]
                centre[p, a] = ref_pos[moving[ws], a] + q[i0 + a] + r_c[p, a]
            x = centre[p, 0]
        else:
            n = moving[n_ws + p - n_w]
            x = ref_pos[n, 0] + q[vidx[n, 0]]
        s = x / le
        if ring:
            s -= n_el * math.floor(s / n_el)
        e = int(s)
        if e > n_el - 1:
            e = n_el - 1
        if e < 0:
            e = 0
        xi = s - e
        xi2 = xi * xi
        xi3 = xi2 * xi
        b = point_beam[p]
        for k in range(4):
            w_wt[p, k] = wscale[b, 0, k] * (((wpoly[b, 0, k, 0] + wpoly[b, 0, k, 1] * xi) + wpoly[b, 0, k, 2] * xi2)
                                            + wpoly[b, 0, k, 3] * xi3)
            v_wt[p, k] = wscale[b, 1, k] * (((wpoly[b, 1, k, 0] + wpoly[b, 1, k, 1] * xi) + wpoly[b, 1, k, 2] * xi2)
                                            + wpoly[b, 1, k, 3] * xi3)
        w_loc[p, 0] = beam_dofs[b, e, 0]
        w_loc[p, 1] = beam_dofs[b, e, 1]
        w_loc[p, 2] = beam_dofs[b, e + 1, 0]
        w_loc[p, 3] = beam_dofs[b, e + 1, 1]
        v_loc[p, 0] = beam_dofs[b, e, 2]
        v_loc[p, 1] = beam_dofs[b, e, 3]
        v_loc[p, 2] = beam_dofs[b, e + 1, 2]
        v_loc[p, 3] = beam_dofs[b, e + 1, 3]
        ww = 0.0
        wdd = 0.0
        vv = 0.0
        vvd = 0.0
        for k in range(4):
            gi = track_ode2[w_loc[p, k]]
            ww += w_wt[p, k] * q[gi]
            wdd += w_wt[p, k] * qd[gi]
            gv = track_ode2[v_loc[p, k]]
            vv += v_wt[p, k] * q[gv]
            vvd += v_wt[p, k] * qd[gv]
        w9[p] = ww
        wd9[p] = wdd
        if p < n_w:
            vl8[p] = vv
            vd8[p] = vvd
    for p in range(n_w):
        ws = p // 2
        i0 = vidx[moving[ws], 0]
        wx, wy, wz = omega5[ws, 0], omega5[ws, 1], omega5[ws, 2]
        ax, ay, az = R5[ws, 0, 1], R5[ws, 1, 1], R5[ws, 2, 1]
        vz_centre = qd[i0 + 2] + wx * r_c[p, 1] - wy * r_c[p, 0]
        kin[0, p] = centre[p, 2] - r0 - w9[p]
        kin[1, p] = vz_centre - wd9[p]
        kin[2, p] = ref_pos[moving[ws], 1] + q[i0 + 1] - vl8[p]
        kin[3, p] = qd[i0 + 1] - vy_rail[p]  # relative to the rail (its low-passed velocity), like kin[2]
        kin[4, p] = math.atan2(-ax, ay)
        spin = wx * ax + wy * ay + wz * az
        # the wheelset's own yaw rate: the global omega_z also holds the spin's part along the rolled axle,
        # Omega a_z, which the surface speed r Omega already carries (the numpy path's expression)
        kin[5, p] = wz - spin * az
        kin[6, p] = qd[i0]
        kin[7, p] = spin


@njit_cached
def contact_lead_x(ax: float, ay: float, az: float, py: float, pz: float, angle: float, side_sign: float) -> float:
    """x of the contact point (from the wheelset centre, track frame) where the contact normal meets the axle.

    The rail is straight along x: its contact normal ``n = (0, -side sin(delta), cos(delta))`` holds for any
    x along the contact line at lateral ``py`` and height ``pz``. On a wheel (a body of revolution) the
    normal passes through the axle ``a``; so the point is the x with ``(r x n) . a = 0``::

        x = a_x (p_y n_z - p_z n_y) / (n_z a_y - n_y a_z)

    ``-psi (p_y - side r tan(delta))`` for a yawed axle: the wheel-centre offset ``-psi l`` and the classical
    lead ``side psi r tan(delta)`` of the flange contact (21 mm at 70 deg, r = 0.39 m, 20 mrad). Applied
    there, the normal force has no moment about the axle (it does no work on the spin) and the creep
    forces work on the slip of the creepages (docs/model.md, "Wheel-rail contact").
    """
    ny = -side_sign * math.sin(angle)
    nz = math.cos(angle)
    return ax * (py * nz - pz * ny) / (nz * ay - ny * az)


@njit_cached
def wheel_loads(q, vidx, ref_pos, rail_lat, R5, w9, vl8, fx, fy, fz, lat, depth, angle, side_sign, kappa_w, Fw, f_v, moving):
    """Total wheel forces (n_wheels, 3) and the wheelset generalized forces (rows ``moving[:n_wheelsets]`` of ``f_v``).

    Torques about the wheelset centre of both contact points (tread, flange) of each wheel,
    turned into body-frame torques (Lie-group nodes); wheels ``2 ws`` and ``2 ws + 1`` are on wheelset ``ws``.
    Each point's force acts at its lead (:func:`contact_lead_x`: the normal through the axle, ``angle`` the
    contact angles, ``side_sign`` +1 left); ``kappa_w`` (n_wheels,) the track's yaw rate per unit speed at each
    wheel (0 off a curve): the wheel's yaw moment times it is added to the wheelset's x force
    (:meth:`~rackfem.simulation.coupling.TrainTrackCoupling.evaluate_reference`, docs/model.md "Curves").
    """
    for ws in range(Fw.shape[0] // 2):
        tx = 0.0
        ty = 0.0
        tz = 0.0
        fsum0 = 0.0
        fsum1 = 0.0
        fsum2 = 0.0
        curving = 0.0
        n = moving[ws]
        i0 = vidx[n, 0]
        py0 = ref_pos[n, 1] + q[i0 + 1]
        pz0 = ref_pos[n, 2] + q[i0 + 2]
        ax = R5[ws, 0, 1]
        ay = R5[ws, 1, 1]
        az = R5[ws, 2, 1]
        for side in range(2):
            p = 2 * ws + side
            a0 = 0.0
            a1 = 0.0
            a2 = 0.0
            tzp = 0.0
            for c in range(2):
                py = rail_lat[p] + vl8[p] - py0 + lat[c, p]
                pz = w9[p] - pz0 - depth[c, p]
                px = contact_lead_x(ax, ay, az, py, pz, angle[c, p], side_sign[p])
                tx += py * fz[c, p] - pz * fy[c, p]
                ty += pz * fx[c, p] - px * fz[c, p]
                tzp += px * fy[c, p] - py * fx[c, p]
                a0 += fx[c, p]
                a1 += fy[c, p]
                a2 += fz[c, p]
            tz += tzp
            curving += kappa_w[p] * tzp
            Fw[p, 0] = a0
            Fw[p, 1] = a1
            Fw[p, 2] = a2
            fsum0 += a0
            fsum1 += a1
            fsum2 += a2
        f_v[n, 0] = fsum0 + curving
        f_v[n, 1] = fsum1
        f_v[n, 2] = fsum2
        for a in range(3):
            f_v[n, 3 + a] = R5[ws, 0, a] * tx + R5[ws, 1, a] * ty + R5[ws, 2, a] * tz


@njit_cached
def track_loads(f_t, w_loc, w_wt, v_loc, v_wt, fz9, fy8):
    """Consistent nodal loads of the point forces (vertical; wheels, then pinions) and the lateral wheel forces on the rails."""
    f_t[:] = 0.0
    for p in range(fz9.shape[0]):
        for k in range(4):
            f_t[w_loc[p, k]] += w_wt[p, k] * fz9[p]
    for p in range(fy8.shape[0]):
        for k in range(4):
            f_t[v_loc[p, k]] += v_wt[p, k] * fy8[p]


@njit_cached
def flex_contact(q, qd, mode_idx, phi_c, tangential_rates, kin):
    """Add the elastic displacement of the contact points to the contact kinematics.

    ``mode_idx`` (n_wheelsets, m) global ODE2 indices of the modal coordinates of each wheelset,
    ``phi_c`` (n_wheels, 3, m) mode shapes at the contact points. Adds ``u_z`` to the vertical gap,
    ``du_z`` to its rate, ``u_y`` / ``du_y`` to the lateral displacement / velocity and
    ``du_x`` to the forward velocity (rows of ``WheelRailContact.KINEMATICS_ROWS``; the last two
    only if ``tangential_rates``).
    """
    m = mode_idx.shape[1]
    for p in range(kin.shape[1]):
        ws = p // 2
        ux = 0.0
        uy = 0.0
        uz = 0.0
        vx = 0.0
        vy = 0.0
        vz = 0.0
        for k in range(m):
            gi = mode_idx[ws, k]
            a = q[gi]
            b = qd[gi]
            ux += phi_c[p, 0, k] * a
            uy += phi_c[p, 1, k] * a
            uz += phi_c[p, 2, k] * a
            vx += phi_c[p, 0, k] * b
            vy += phi_c[p, 1, k] * b
            vz += phi_c[p, 2, k] * b
        kin[0, p] += uz
        kin[1, p] += vz
        kin[2, p] += uy
        if tangential_rates:
            kin[3, p] += vy
            kin[6, p] += vx


@njit_cached
def flex_forces(phi_c, phi_j, Fw, Fj, out):
    """Modal forces (n_wheelsets m,) of the wheel forces ``Fw`` and the journal forces ``Fj`` (n_wheels, 3)."""
    m = phi_c.shape[2]
    out[:] = 0.0
    for p in range(Fw.shape[0]):
        base = (p // 2) * m
        for k in range(m):
            s = 0.0
            for a in range(3):
                s += phi_c[p, a, k] * Fw[p, a] + phi_j[p, a, k] * Fj[p, a]
            out[base + k] += s


@njit_cached
def pinion_mesh_point(q, qd, i0, phi, out):
    """Elastic displacement and velocity of the flexible pinion's mesh point.

    ``phi`` (3, m) mode shapes at the mesh point, ``i0`` the global ODE2 index of the first of
    the m consecutive modal coordinates; fills ``out`` (6,) with ``u_x, u_y, u_z, du_x, du_y, du_z``.
    """
    m = phi.shape[1]
    for a in range(3):
        u = 0.0
        v = 0.0
        for k in range(m):
            u += phi[a, k] * q[i0 + k]
            v += phi[a, k] * qd[i0 + k]
        out[a] = u
        out[3 + a] = v


@njit_cached
def pinion_modal_forces(phi, fx, fz, out):
    """Modal forces ``Phi^T (F_x, 0, F_z)`` (m,) of the mesh force on the flexible pinion."""
    for k in range(phi.shape[1]):
        out[k] = phi[0, k] * fx + phi[2, k] * fz
