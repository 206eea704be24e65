"""Contact law of a pinion entering the rack over a sprung entry piece (docs/model.md, "Rack entry").

The pinion arrives on adhesion with an arbitrary tooth phase relative to the rack. From the entry
chainage ``x_e`` on, the rack is an *entry piece* of length ``L`` (one rigid body, vertical
coordinate ``z_e``, on springs, :mod:`rackfem.simulation.rack_entry`) whose front is a ramp: over
``L_r`` its teeth rise from the working depth ``h_w`` below their nominal height to it, along a
cubic without a kink at either end (a kink would hit the pinion with the vertical speed ``v h_w /
L_r``). The piece's springs stand on the track's rack supports, so the piece follows the rack's
deflection ``w`` under the pinion. The pinion meets the piece with the centre-distance increase::

    a = dz - (w + z_e - r(x)),      r(x) = (h_w + c_r) (1 - 3 u^2 + 2 u^3),  u = (x - x_e) / L_r in [0, 1]

with the clearance ``c_r`` (:data:`RAMP_CLEARANCE_M`) of the front below the pinion tip.

(``dz`` the pinion's height above its nominal engaged position, ``a = h_w`` the pinion tip on the
rack tooth tops). Beyond the piece the rack is the flexible rack of the track (``z_e`` replaced by
its deflection, ``r = 0``).

Tooth phase. The tangential approach of the driving flank ``delta_t`` of
:class:`~rackfem.gear.mesh_force.PinionRackMesh` grows without bound along the track; at the
entry it is referred to the rack's teeth by a phase shift ``s`` fixed at the arrival (the first
evaluation at ``x >= x_e``) so that the arriving pinion tooth sits ``phi`` pitches past the centre
of a rack gap (``phi = 0``: centred in a gap, ``0.5``: on a rack tooth top), and wrapped to one
base pitch around the gap centre ``c = -b_n / 2``::

    d = delta_t + s - p_b round((delta_t + s - c) / p_b)

Both flanks are straight at the pressure angle (the Strub rack), so a pinion tooth whose tip is at
the rack tooth tops (``a = h_w``) still fits into a gap when ``|d - c| <= b_n / 2 + sin(alpha) h_w``
(the gap widens by ``tan(alpha)`` per unit height on each side). There the flank law of
:class:`~rackfem.gear.mesh_force.PinionRackMesh` applies with ``d`` as the tangential approach and
``a`` as the centre-distance change (``delta_1 = d - sin(alpha) a``, ``delta_2 = -d - sin(alpha) a -
b_n``): the pinion slides down a flank into the gap, wedging the piece down by the flank force's
vertical part. Otherwise the pinion tip stands on a rack tooth top land: a vertical contact of
penetration ``h_w - a`` (stiffness ``k_t``, the damping of the mesh law), frictionless, pushing the
piece down and the pinion up. At the boundary the two laws meet continuously when the tip is at
the tops (``a = h_w``: both zero).

The pinion is *engaged* from the first evaluation in a gap with the engagement depth ``h_w - a``
at least :data:`ENGAGED_DEPTH_FRACTION` of ``h_w`` (latched); the drive hands over from then on.
"""

from __future__ import annotations

import logging
import math
from typing import NamedTuple

from rackfem.gear.mesh_force import SEPARATED, MeshForce, PinionRackMesh

logger = logging.getLogger(__name__)

__all__ = ["ENGAGED_DEPTH_FRACTION", "RAMP_CLEARANCE_M", "BEFORE_ENTRY", "IN_GAP", "ON_TOOTH_TOP", "EntryContact", "RackEntryLaw",
           "tooth_drop_distance_m", "drop_distance_m"]

#: fraction of the working depth that counts as engaged: the tooth is in a gap and the piece nearly back on its
#: stop (the contact ratio of the Strub pair falls to 1 only at 66 % of the depth, rackfem.analysis.rack_safety)
ENGAGED_DEPTH_FRACTION = 0.9

#: the piece's front sits this far below the pinion tip circle (m): the pinion, sunk on the track with its
#: wheelset by the rail deflection and the Hertz approach (about 1-2 mm below the rack's own deflection), then
#: meets the ramp without a step; assumption
RAMP_CLEARANCE_M = 0.005

BEFORE_ENTRY = 0   # the pinion before the entry chainage: no rack under it
IN_GAP = 1         # a pinion tooth in a rack gap: the flank law
ON_TOOTH_TOP = 2   # the pinion tip on a rack tooth top land


class EntryContact(NamedTuple):
    """One evaluation of the entry contact.

    Attributes
    ----------
    mesh
        The flank forces (:class:`~rackfem.gear.mesh_force.MeshForce`, with the tooth-top force
        added to ``force_z_N``; ``normal_force_N`` is the flank force alone).
    top_force_N
        Normal force of the tooth-top contact (on the pinion along +z, on the rack along -z).
    region
        :data:`BEFORE_ENTRY`, :data:`IN_GAP` or :data:`ON_TOOTH_TOP`.
    depth_m
        Engagement depth ``h_w - a`` (m; the pinion tip below the rack tooth tops).
    on_piece
        The mesh point lies on the entry piece.
    """

    mesh: MeshForce
    top_force_N: float
    region: int
    depth_m: float
    on_piece: bool


_NO_FORCE = MeshForce(0.0, 0.0, 0.0, 0.0, 0.0, SEPARATED, 0.0, 0.0)


class RackEntryLaw:
    """The entry contact of one pinion: flank law with the wrapped tooth phase, and the tooth-top contact.

    Parameters
    ----------
    mesh
        The pinion's mesh law (geometry, stiffness table, damping, predictor, references).
    working_depth_m
        ``h_w = (h_a,pinion + h_a,rack) m`` (:func:`rackfem.analysis.rack_safety.working_depth_m`).
    entry_x_m
        Position ``x_e`` of the piece's start along the track (the pinion centre's coordinate).
    piece_length_m, ramp_length_m
        ``L`` and ``L_r`` (``0 < L_r < L``).
    top_stiffness_n_per_m
        ``k_t`` of the tooth-top contact.
    phase_offset
        ``phi``: the arriving pinion tooth's offset from a gap centre, in pitches (``[0, 1)``).
    """

    def __init__(self, mesh: PinionRackMesh, *, working_depth_m: float, entry_x_m: float, piece_length_m: float,
                 ramp_length_m: float, top_stiffness_n_per_m: float, phase_offset: float):
        if not (0.0 < ramp_length_m < piece_length_m) or working_depth_m <= 0.0 or top_stiffness_n_per_m <= 0.0:
            raise ValueError("expected 0 < ramp length < piece length, a working depth and a top stiffness > 0")
        self.mesh = mesh
        self.h_w = float(working_depth_m)
        self.x_e = float(entry_x_m)
        self.length_m = float(piece_length_m)
        self.ramp_m = float(ramp_length_m)
        self.k_top = float(top_stiffness_n_per_m)
        self.c_top = mesh.damping_N_s_per_m
        self.phase_offset = float(phase_offset) % 1.0
        self.centre_m = -0.5 * mesh.normal_backlash_m
        self.gap_half_width_m = 0.5 * mesh.normal_backlash_m + mesh.sin_alpha * self.h_w
        self.shift_m: float | None = None      # phase shift s, fixed at the arrival
        self.engaged = False

    # ------------------------------------------------------------------ geometry
    def tangential_approach_m(self, theta_rad: float, x_m: float, rack_ux_m: float = 0.0) -> float:
        """``delta_t`` of the mesh law (unwrapped), m."""
        m = self.mesh
        return m.base_radius_m * (theta_rad - m.theta_ref_rad) - m.cos_alpha * (x_m - m.x_ref_m - rack_ux_m)

    def wrap_m(self, delta_t_m: float) -> float:
        """The phase-shifted approach wrapped to one base pitch around the gap centre (``d``), m."""
        pb = self.mesh.base_pitch_m
        d = delta_t_m + (self.shift_m or 0.0)
        return d - pb * round((d - self.centre_m) / pb)

    def in_gap(self, d_m: float) -> bool:
        """Whether a pinion tooth at wrapped approach ``d_m`` lies over a rack gap (else over a tooth top)."""
        return abs(d_m - self.centre_m) <= self.gap_half_width_m

    def ramp_m_at(self, x_m: float) -> float:
        """Lowering ``r(x)`` of the piece's teeth on its ramp (m; 0 beyond the ramp and off the piece)."""
        u = (x_m - self.x_e) / self.ramp_m
        if u < 0.0 or u >= 1.0:
            return 0.0
        return (self.h_w + RAMP_CLEARANCE_M) * (1.0 - u * u * (3.0 - 2.0 * u))

    def ramp_slope_at(self, x_m: float) -> float:
        """``dr / dx`` on the ramp (0 elsewhere)."""
        u = (x_m - self.x_e) / self.ramp_m
        if u < 0.0 or u >= 1.0:
            return 0.0
        return -6.0 * (self.h_w + RAMP_CLEARANCE_M) * u * (1.0 - u) / self.ramp_m

    def on_piece(self, x_m: float) -> bool:
        """Whether ``x_m`` lies on the entry piece."""
        return self.x_e <= x_m <= self.x_e + self.length_m

    def arrive(self, theta_rad: float, x_m: float, rack_ux_m: float = 0.0) -> None:
        """Fix the phase shift so that the pinion at (``theta_rad``, ``x_m``) sits ``phi`` pitches past a gap centre."""
        self.shift_m = 0.0
        d_t = self.tangential_approach_m(theta_rad, x_m, rack_ux_m)
        self.shift_m = self.centre_m + self.phase_offset * self.mesh.base_pitch_m - d_t
        logger.info("rack entry: pinion arrives at x = %.3f m, tooth phase %.3f pitch from a gap centre", x_m, self.phase_offset)

    # ------------------------------------------------------------------ the law
    def evaluate(self, theta_rad: float, omega_rad_per_s: float, x_m: float, v_m_per_s: float, dz_m: float = 0.0,
                 vz_m_per_s: float = 0.0, rack_ux_m: float = 0.0, rack_vx_m_per_s: float = 0.0, rack_uz_m: float = 0.0,
                 rack_vz_m_per_s: float = 0.0) -> EntryContact:
        """The entry contact for one pinion state (arguments as :meth:`PinionRackMesh.evaluate`).

        ``rack_uz_m``, ``rack_vz_m_per_s``: on the piece its vertical coordinate and rate, beyond it
        the rack's deflection at the mesh point. The first call at ``x_m >= x_e`` fixes the phase
        (:meth:`arrive`).
        """
        if x_m < self.x_e:
            return EntryContact(_NO_FORCE, 0.0, BEFORE_ENTRY, 0.0, False)
        if self.shift_m is None:
            self.arrive(theta_rad, x_m, rack_ux_m)
        m = self.mesh
        piece = x_m <= self.x_e + self.length_m
        r = self.ramp_m_at(x_m)
        r_dot = self.ramp_slope_at(x_m) * v_m_per_s
        uz, vz = rack_uz_m - r, rack_vz_m_per_s - r_dot
        a = dz_m - uz
        d_t = self.tangential_approach_m(theta_rad, x_m, rack_ux_m)
        d = self.wrap_m(d_t)
        if self.in_gap(d):
            # the flank law with the wrapped approach: the shift enters as a rack displacement along x
            ux = rack_ux_m + (d - d_t) / m.cos_alpha
            f = m.evaluate(theta_rad, omega_rad_per_s, x_m, v_m_per_s, dz_m, vz_m_per_s, ux, rack_vx_m_per_s, uz, vz)
            depth = self.h_w - a
            if not self.engaged and depth >= ENGAGED_DEPTH_FRACTION * self.h_w:
                self.engaged = True
            return EntryContact(f, 0.0, IN_GAP, depth, piece)
        pen = self.h_w - a
        pen_dot = -(vz_m_per_s - vz)
        p = pen + 0.5 * m.predictor_step_s * pen_dot
        top = 0.0
        if p > 0.0:
            top = max(0.0, self.k_top * p + self.c_top * pen_dot)
        f = MeshForce(0.0, 0.0, top, 0.0, 0.0, SEPARATED, d - m.sin_alpha * a, m.driving_phase_m(theta_rad))
        return EntryContact(f, top, ON_TOOTH_TOP, pen, piece)

    def drop_distance_m(self, speed_mismatch: float) -> float:
        """Track distance from the arrival until the pinion tooth reaches a gap (m), :func:`tooth_drop_distance_m`."""
        m = self.mesh
        return tooth_drop_distance_m(m.base_pitch_m, self.gap_half_width_m, m.cos_alpha, self.phase_offset, speed_mismatch)


def tooth_drop_distance_m(base_pitch_m: float, gap_half_width_m: float, cos_alpha: float, phase_offset: float,
                          speed_mismatch: float) -> float:
    """Track distance the pinion travels from its arrival until its tooth reaches a gap (m; 0: in a gap at once).

    The mismatch ``eps`` of the pinion speed (``omega r = (1 + eps) v``) moves the wrapped approach by
    ``eps cos(alpha)`` per metre of track; the tooth starts ``phi p_b`` past a gap centre. ``inf``
    when it stands on a top and ``eps = 0``.
    """
    d0 = (phase_offset % 1.0) * base_pitch_m
    if d0 <= gap_half_width_m or d0 >= base_pitch_m - gap_half_width_m:
        return 0.0
    if speed_mismatch == 0.0:
        return math.inf
    to_go = (base_pitch_m - gap_half_width_m - d0) if speed_mismatch > 0.0 else (d0 - gap_half_width_m)
    return to_go / (abs(speed_mismatch) * cos_alpha)


def drop_distance_m(scenario, phase_offset: float, speed_mismatch: float) -> float:
    """:func:`tooth_drop_distance_m` for the pinion and rack of ``scenario`` (geometry only, no stiffness table)."""
    from rackfem.analysis.rack_safety import working_depth_m
    from rackfem.gear.strub import StrubGeometry

    g = StrubGeometry.from_rack_parameters(scenario.rack)
    sa, ca = math.sin(g.pressure_angle_rad), math.cos(g.pressure_angle_rad)
    b_n = float(scenario.rack.backlash_m) * ca
    return tooth_drop_distance_m(g.base_pitch_m, 0.5 * b_n + sa * working_depth_m(g), ca, phase_offset, speed_mismatch)
