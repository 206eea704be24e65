"""Track alignment along the chainage: plan (straights, clothoid transitions, canted curves) and profile.

The alignment is validated with the scenario. The simulation uses its profile (gravity along the
gradient changes, :mod:`rackfem.simulation.alignment_loads`; docs/model.md, "Gradient changes")
and its plan in track-following coordinates: steady curves with cant (docs/model.md, "Curves") and
transitions and curve entries under the run (docs/model.md, "Curve transitions").

Conventions
-----------
* Chainage ``s`` (m): horizontal (plan) distance along the track centre line, as line data and
  alignment design use it; the distance along the inclined track is :meth:`Alignment.track_distance_m`.
* Plan: ``x`` along the initial direction, ``y`` to its left; heading ``psi`` from ``x``
  towards ``y``; curvature ``kappa = d psi / d s`` (1/m), positive for a curve to the left
  (``radius_m > 0``), negative to the right.
* Cant ``h`` (m, the height difference of the rail tops) is signed with the curvature: in a
  curve it raises the outer rail (for a left curve the right rail). ``rail_centre_distance_m``
  ``s_0`` converts it to the cant angle ``asin(h / s_0)``.
* Gradient ``g`` (per mille) ``= 1000 dz / ds``, positive rising with ``s``; elevation ``z``.

Segments
--------
Two independent layers, each a chain of segments that tile the chainage from the first one's
start:

* plan: ``straight``; ``curve`` (constant curvature ``1 / radius_m``, constant cant ``cant_m``
  and gauge widening ``gauge_widening_m``); ``transition`` (a clothoid: curvature, cant and gauge
  widening linear in ``s`` between the neighbouring segments; optional ``radius_start_m``,
  ``radius_end_m``, ``cant_start_m``, ``cant_end_m`` must then match the neighbours). A cant
  change needs a transition; a curvature step without one is accepted (as in station throats).
* profile: ``gradient`` (constant ``gradient_permille``); ``vertical_curve`` (parabolic: the
  gradient linear in ``s``, ``z'' = 1 / radius_m``, positive in a sag, negative on a crest; its
  length may be left out and is then ``radius_m (g_1 - g_0) / 1000`` from the neighbouring
  gradients; one that starts the profile starts from ``track.gradient_permille``). A gradient
  change needs a vertical curve.

Without plan segments the track is straight; without profile segments it has the constant
``track.gradient_permille``. Beyond the last (before the first) segment every quantity continues
with its end (start) value: constant curvature, cant and gradient.

Clothoid plan position
----------------------
With ``psi(u) = psi_0 + kappa_0 u + c u^2 / 2`` (``c = (kappa_1 - kappa_0) / L``), completing the
square (``w = u + kappa_0 / c``) turns ``x + i y = integral exp(i psi) du`` into Fresnel integrals
(``scipy.special.fresnel``, ``S(z) = int_0^z sin(pi t^2 / 2) dt``, ``C`` likewise)::

    x + i y = z_0 + exp(i (psi_0 - kappa_0^2 / (2 c))) sqrt(pi / |c|) [C(t) + i sgn(c) S(t)]_{t_0}^{t_1},
    t = w sqrt(|c| / pi)

Cant deficiency and lateral acceleration
----------------------------------------
Closed forms (e.g. EN 13803; Esveld, *Modern Railway Track*, 2001, Ch. 2), ``g_n`` standard gravity::

    a_q = v^2 / R - g_n h / s_0                 uncompensated lateral acceleration (small cant angle)
    I   = s_0 v^2 / (g_n R) - h                 cant deficiency (m)
    v_eq = sqrt(g_n R h / s_0)                  equilibrium speed

and, exact in the plane of the canted track (cant angle ``phi = asin(h / s_0)``),
``a_q = (v^2 / R) cos(phi) - g_n sin(phi)``.
"""

from __future__ import annotations

import csv
import difflib
import logging
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.special import fresnel

from rackfem.errors import ScenarioError

logger = logging.getLogger(__name__)

__all__ = [
    "PLAN_TYPES",
    "PROFILE_TYPES",
    "SEGMENT_KEYS",
    "PlanSegment",
    "ProfileSegment",
    "Alignment",
    "AlignmentLimits",
    "parse_alignment",
    "read_alignment_csv",
    "alignment_from_scenario",
    "check_alignment",
    "uncompensated_lateral_acceleration_m_per_s2",
    "cant_deficiency_m",
    "equilibrium_speed_m_per_s",
    "steady_curving_track_forces_n",
    "clothoid_point",
]

STANDARD_GRAVITY_M_PER_S2 = 9.80665
PLAN_TYPES = ("straight", "transition", "curve")
PROFILE_TYPES = ("gradient", "vertical_curve")
#: Keys a segment may carry, per type (``type`` and ``start_m`` always allowed).
SEGMENT_KEYS: dict[str, tuple[str, ...]] = {
    "straight": ("length_m",),
    "curve": ("length_m", "radius_m", "cant_m", "gauge_widening_m"),
    "transition": ("length_m", "radius_start_m", "radius_end_m", "cant_start_m", "cant_end_m"),
    "gradient": ("length_m", "gradient_permille"),
    "vertical_curve": ("length_m", "radius_m"),
}
_REQUIRED = {"straight": ("length_m",), "curve": ("length_m", "radius_m"), "transition": ("length_m",),
             "gradient": ("length_m", "gradient_permille"), "vertical_curve": ("radius_m",)}
_ALL_KEYS = ("type", "start_m") + tuple(sorted({k for v in SEGMENT_KEYS.values() for k in v}))
#: Position tolerance of the gap / overlap check (m) and of matching neighbours.
POSITION_TOLERANCE_M = 1e-6
CURVATURE_TOLERANCE_PER_M = 1e-9
CANT_TOLERANCE_M = 1e-6
GRADIENT_TOLERANCE_PERMILLE = 0.01


# ================================================================================ closed forms
def uncompensated_lateral_acceleration_m_per_s2(speed_m_per_s: ArrayLike, radius_m: ArrayLike, cant_m: ArrayLike,
                                                rail_centre_distance_m: float, *, exact: bool = False,
                                                gravity_m_per_s2: float = STANDARD_GRAVITY_M_PER_S2) -> NDArray:
    """Uncompensated lateral acceleration ``a_q = v^2 / R - g h / s_0`` (m/s^2, module docstring).

    Parameters
    ----------
    speed_m_per_s, radius_m, cant_m
        Speed, curve radius (inf: straight) and cant (m).
    rail_centre_distance_m
        ``s_0``, distance of the rail centres (m).
    exact
        The acceleration in the plane of the canted track, ``(v^2 / R) cos(phi) - g sin(phi)``
        with ``sin(phi) = h / s_0``, instead of the small-angle form.
    """
    v = np.asarray(speed_m_per_s, dtype=float)
    k = 1.0 / np.asarray(radius_m, dtype=float)
    sin_phi = np.asarray(cant_m, dtype=float) / rail_centre_distance_m
    if exact:
        return v * v * k * np.sqrt(1.0 - sin_phi * sin_phi) - gravity_m_per_s2 * sin_phi
    return v * v * k - gravity_m_per_s2 * sin_phi


def cant_deficiency_m(speed_m_per_s: ArrayLike, radius_m: ArrayLike, cant_m: ArrayLike, rail_centre_distance_m: float,
                      gravity_m_per_s2: float = STANDARD_GRAVITY_M_PER_S2) -> NDArray:
    """Cant deficiency ``I = s_0 v^2 / (g R) - h`` (m; negative: cant excess)."""
    v = np.asarray(speed_m_per_s, dtype=float)
    return rail_centre_distance_m * v * v / (gravity_m_per_s2 * np.asarray(radius_m, dtype=float)) - np.asarray(cant_m, dtype=float)


def equilibrium_speed_m_per_s(radius_m: ArrayLike, cant_m: ArrayLike, rail_centre_distance_m: float,
                              gravity_m_per_s2: float = STANDARD_GRAVITY_M_PER_S2) -> NDArray:
    """Speed at which the cant balances the centripetal acceleration, ``sqrt(g R h / s_0)`` (m/s)."""
    return np.sqrt(gravity_m_per_s2 * np.abs(np.asarray(radius_m, dtype=float)) * np.asarray(cant_m, dtype=float)
                   / rail_centre_distance_m)


def steady_curving_track_forces_n(mass_kg: float, speed_m_per_s: ArrayLike, radius_m: ArrayLike, cant_m: ArrayLike,
                                  rail_centre_distance_m: float, gradient_rad: float = 0.0,
                                  gravity_m_per_s2: float = STANDARD_GRAVITY_M_PER_S2) -> tuple[NDArray, NDArray]:
    """Resultant track force on a body running steadily through a curve, in the canted track plane (N).

    The body (mass ``m``) moves at speed ``v`` along a track inclined by the gradient ``theta`` on
    a plan circle of radius ``R``: its acceleration is ``v_h^2 / R`` horizontal towards the
    centre, ``v_h = v cos(theta)``. The track plane is tilted by the cant angle
    ``phi = asin(h / s_0)`` down towards the centre, so the rails must supply ``m (a - g)``, whose
    components are::

        lateral (in the plane, towards the centre)  Y = m (v_h^2 / R cos(phi) - g cos(theta) sin(phi))
        normal to the plane                           N = m (v_h^2 / R sin(phi) + g cos(theta) cos(phi))

    ``Y`` is the sum of the lateral wheel (and flange) forces of a quasi-statically curving
    vehicle, ``N`` the sum of its wheel normal forces: the balance a steady-curving simulation
    must reproduce (on level track ``Y / m`` is the exact ``a_q``). At the equilibrium speed
    (``v_h^2 / R = g cos(theta) tan(phi)``) ``Y = 0`` and ``N = m g cos(theta) / cos(phi)``.

    Returns
    -------
    lateral_n, normal_n
        ``Y`` and ``N`` (N).
    """
    v = np.asarray(speed_m_per_s, dtype=float) * math.cos(gradient_rad)
    k = 1.0 / np.asarray(radius_m, dtype=float)
    sin_phi = np.asarray(cant_m, dtype=float) / rail_centre_distance_m
    cos_phi = np.sqrt(1.0 - sin_phi * sin_phi)
    g = gravity_m_per_s2 * math.cos(gradient_rad)
    return (mass_kg * (v * v * k * cos_phi - g * sin_phi), mass_kg * (v * v * k * sin_phi + g * cos_phi))


def clothoid_point(u_m: ArrayLike, curvature_start_per_m: float, curvature_rate_per_m2: float,
                   heading_start_rad: float = 0.0) -> NDArray:
    """``integral_0^u exp(i psi(t)) dt`` for ``psi = psi_0 + kappa_0 t + c t^2 / 2`` (complex, m).

    Straight (``kappa_0 = c = 0``), circular arc (``c = 0``) and clothoid (Fresnel integrals,
    module docstring). A clothoid whose heading change from the curvature rate is below 1e-12 rad
    over ``u`` is integrated as an arc of the mean curvature (heading error < 1e-12 rad).
    """
    u = np.asarray(u_m, dtype=float)
    k0, c, psi0 = float(curvature_start_per_m), float(curvature_rate_per_m2), float(heading_start_rad)
    if abs(c) * float(np.max(np.abs(u), initial=0.0)) ** 2 < 2e-12:
        k = k0 + 0.5 * c * u
        small = np.abs(k * u) < 1e-8
        arc = np.where(small, u * (1.0 + 0.5j * k * u - (k * u) ** 2 / 6.0),
                       (np.exp(1j * k * u) - 1.0) / (1j * np.where(small, 1.0, k)))
        return np.exp(1j * psi0) * arc
    w0 = k0 / c
    scale = math.sqrt(abs(c) / math.pi)
    sgn = math.copysign(1.0, c)
    s1, c1 = fresnel((u + w0) * scale)
    s0, c0 = fresnel(w0 * scale)
    phase = psi0 - k0 * k0 / (2.0 * c)
    return np.exp(1j * phase) * math.sqrt(math.pi / abs(c)) * ((c1 - c0) + 1j * sgn * (s1 - s0))


# ================================================================================ segments
@dataclass(frozen=True)
class PlanSegment:
    """One plan segment: curvature, cant and gauge widening linear in ``s`` (constant in a curve)."""

    kind: str
    start_m: float
    length_m: float
    curvature_start_per_m: float
    curvature_end_per_m: float
    cant_start_m: float
    cant_end_m: float
    widening_start_m: float
    widening_end_m: float

    @property
    def end_m(self) -> float:
        return self.start_m + self.length_m


@dataclass(frozen=True)
class ProfileSegment:
    """One profile segment: gradient linear in ``s`` (constant in a gradient segment), per mille."""

    kind: str
    start_m: float
    length_m: float
    gradient_start_permille: float
    gradient_end_permille: float

    @property
    def end_m(self) -> float:
        return self.start_m + self.length_m


@dataclass(frozen=True)
class AlignmentLimits:
    """Line limits a segment is checked against (the ``track`` scenario keys of the same names)."""

    min_curve_radius_m: float = 60.0
    max_cant_m: float = 0.11
    rail_centre_distance_m: float = 1.07
    gauge_m: float = 1.0
    default_gradient_permille: float = 0.0


class Alignment:
    """A validated alignment; every function takes the chainage ``s`` (m, scalar or array).

    Build with :func:`parse_alignment` (rows of the scenario table or of a CSV file) or
    :func:`alignment_from_scenario`.
    """

    def __init__(self, plan: Sequence[PlanSegment], profile: Sequence[ProfileSegment], limits: AlignmentLimits,
                 start_m: float = 0.0):
        self.plan = tuple(plan)
        self.profile = tuple(profile)
        self.limits = limits
        self.start_m = float(start_m)
        k_end = self.plan[-1].curvature_end_per_m if self.plan else 0.0
        h_end = self.plan[-1].cant_end_m if self.plan else 0.0
        w_end = self.plan[-1].widening_end_m if self.plan else 0.0
        k_start = self.plan[0].curvature_start_per_m if self.plan else 0.0
        h_start = self.plan[0].cant_start_m if self.plan else 0.0
        w_start = self.plan[0].widening_start_m if self.plan else 0.0
        plan_end = self.plan[-1].end_m if self.plan else self.start_m
        # open-ended pieces before the first and after the last segment (constant end values)
        self._plan = ((PlanSegment("before", -math.inf, math.inf, k_start, k_start, h_start, h_start, w_start, w_start),)
                      + self.plan + (PlanSegment("after", plan_end, math.inf, k_end, k_end, h_end, h_end, w_end, w_end),))
        g0 = self.profile[0].gradient_start_permille if self.profile else limits.default_gradient_permille
        g1 = self.profile[-1].gradient_end_permille if self.profile else limits.default_gradient_permille
        prof_end = self.profile[-1].end_m if self.profile else self.start_m
        self._profile = ((ProfileSegment("before", -math.inf, math.inf, g0, g0),) + self.profile
                         + (ProfileSegment("after", prof_end, math.inf, g1, g1),))
        # heading, position and elevation at every segment start (integrated once)
        psi, z, self._plan_heading, self._plan_pos = 0.0, 0.0 + 0.0j, [], []
        for seg in self.plan:
            self._plan_heading.append(psi)
            self._plan_pos.append(z)
            c = (seg.curvature_end_per_m - seg.curvature_start_per_m) / seg.length_m
            z = z + complex(clothoid_point(seg.length_m, seg.curvature_start_per_m, c, psi))
            psi = psi + 0.5 * (seg.curvature_start_per_m + seg.curvature_end_per_m) * seg.length_m
        self._plan_heading = [0.0] + self._plan_heading + [psi]
        self._plan_pos = [0.0 + 0.0j] + self._plan_pos + [z]
        elev, self._elevation = 0.0, []
        for seg in self.profile:
            self._elevation.append(elev)
            elev += 0.5 * (seg.gradient_start_permille + seg.gradient_end_permille) * seg.length_m / 1000.0
        self._elevation = [0.0] + self._elevation + [elev]

    # ------------------------------------------------------------------ bookkeeping
    @property
    def length_m(self) -> float:
        """Chainage covered by the segments (the longer layer; 0 with no segments)."""
        ends = [seg.end_m for seg in self.plan[-1:] + self.profile[-1:]]
        return max(ends) - self.start_m if ends else 0.0

    @property
    def is_straight_constant_gradient(self) -> bool:
        """True for the default alignment: no curvature, cant or gradient change anywhere."""
        flat = all(seg.curvature_start_per_m == seg.curvature_end_per_m == 0.0 and seg.cant_start_m == seg.cant_end_m == 0.0
                   and seg.widening_start_m == seg.widening_end_m == 0.0 for seg in self.plan)
        grads = {seg.gradient_start_permille for seg in self.profile} | {seg.gradient_end_permille for seg in self.profile}
        return flat and (not grads or grads == {self.limits.default_gradient_permille})

    @staticmethod
    def _locate(pieces, s: NDArray) -> tuple[NDArray, NDArray]:
        """Piece index of each ``s`` (0: before the first segment, last: after the last) and the
        distance from the piece's reference point (its start; the first segment's start for the
        piece before it)."""
        starts = np.array([p.start_m for p in pieces[1:]])
        idx = np.searchsorted(starts, s, side="right")
        refs = np.concatenate([starts[:1], starts])
        return idx, s - refs[idx]

    def _plan_values(self, s: ArrayLike, start_attr: str, end_attr: str) -> NDArray:
        s = np.asarray(s, dtype=float)
        idx, u = self._locate(self._plan, s)
        a = np.array([getattr(p, start_attr) for p in self._plan])[idx]
        b = np.array([getattr(p, end_attr) for p in self._plan])[idx]
        length = np.array([p.length_m for p in self._plan])[idx]
        frac = np.where(np.isfinite(length), u / np.where(np.isfinite(length), length, 1.0), 0.0)
        return a + (b - a) * frac

    # ------------------------------------------------------------------ plan
    def curvature_per_m(self, s: ArrayLike) -> NDArray:
        """Plan curvature ``1 / R`` (1/m, positive to the left)."""
        return self._plan_values(s, "curvature_start_per_m", "curvature_end_per_m")

    def radius_m(self, s: ArrayLike) -> NDArray:
        """Signed plan radius (m; inf on a straight)."""
        k = self.curvature_per_m(s)
        with np.errstate(divide="ignore"):
            return np.where(k != 0.0, 1.0 / np.where(k != 0.0, k, 1.0), np.inf)

    def cant_m(self, s: ArrayLike) -> NDArray:
        """Signed cant (m): positive raises the right rail (the outer rail of a left curve)."""
        return self._plan_values(s, "cant_start_m", "cant_end_m")

    def cant_angle_rad(self, s: ArrayLike) -> NDArray:
        """Cant angle ``asin(h / s_0)`` (rad, signed as the cant)."""
        return np.arcsin(self.cant_m(s) / self.limits.rail_centre_distance_m)

    def gauge_widening_m(self, s: ArrayLike) -> NDArray:
        """Gauge widening (m)."""
        return self._plan_values(s, "widening_start_m", "widening_end_m")

    def gauge_m(self, s: ArrayLike) -> NDArray:
        """Track gauge including the widening (m)."""
        return self.limits.gauge_m + self.gauge_widening_m(s)

    def heading_rad(self, s: ArrayLike) -> NDArray:
        """Plan heading ``psi`` (rad), 0 at the first segment's start."""
        s = np.asarray(s, dtype=float)
        idx, u = self._locate(self._plan, s)
        k0 = np.array([p.curvature_start_per_m for p in self._plan])[idx]
        k1 = np.array([p.curvature_end_per_m for p in self._plan])[idx]
        length = np.array([p.length_m for p in self._plan])[idx]
        c = np.where(np.isfinite(length), (k1 - k0) / np.where(np.isfinite(length), length, 1.0), 0.0)
        return np.array(self._plan_heading)[idx] + k0 * u + 0.5 * c * u * u

    def position_m(self, s: ArrayLike) -> tuple[NDArray, NDArray]:
        """Plan position ``(x, y)`` of the track centre line (m), the origin at the first segment's start."""
        s = np.asarray(s, dtype=float)
        idx, u = self._locate(self._plan, s)
        out = np.empty(s.shape, dtype=complex)
        for i, p in enumerate(self._plan):
            m = idx == i
            if not np.any(m):
                continue
            c = 0.0 if not math.isfinite(p.length_m) else (p.curvature_end_per_m - p.curvature_start_per_m) / p.length_m
            out[m] = self._plan_pos[i] + clothoid_point(u[m], p.curvature_start_per_m, c, self._plan_heading[i])
        return out.real, out.imag

    # ------------------------------------------------------------------ profile
    def gradient_permille(self, s: ArrayLike) -> NDArray:
        """Gradient (per mille, rising with ``s`` positive)."""
        s = np.asarray(s, dtype=float)
        idx, u = self._locate(self._profile, s)
        g0 = np.array([p.gradient_start_permille for p in self._profile])[idx]
        g1 = np.array([p.gradient_end_permille for p in self._profile])[idx]
        length = np.array([p.length_m for p in self._profile])[idx]
        return g0 + (g1 - g0) * np.where(np.isfinite(length), u / np.where(np.isfinite(length), length, 1.0), 0.0)

    def gradient_rad(self, s: ArrayLike) -> NDArray:
        """Inclination ``atan(g / 1000)`` (rad)."""
        return np.arctan(self.gradient_permille(s) / 1000.0)

    def vertical_curvature_per_m(self, s: ArrayLike) -> NDArray:
        """``z''`` = ``1 / R_v`` (1/m; positive in a sag), 0 on a constant gradient."""
        s = np.asarray(s, dtype=float)
        idx, _ = self._locate(self._profile, s)
        rates = np.array([0.0 if not math.isfinite(p.length_m) else
                          (p.gradient_end_permille - p.gradient_start_permille) / 1000.0 / p.length_m for p in self._profile])
        return rates[idx]

    def elevation_m(self, s: ArrayLike) -> NDArray:
        """Elevation ``z`` (m), 0 at the first segment's start (exact parabola in vertical curves)."""
        s = np.asarray(s, dtype=float)
        idx, u = self._locate(self._profile, s)
        g0 = np.array([p.gradient_start_permille for p in self._profile])[idx] / 1000.0
        return np.array(self._elevation)[idx] + g0 * u + 0.5 * self.vertical_curvature_per_m(s) * u * u

    def track_distance_m(self, s: ArrayLike) -> NDArray:
        """Distance along the inclined track from the first segment's start, ``int sqrt(1 + z'^2) ds`` (m).

        Exact for the piecewise-linear gradient: ``int sqrt(1 + g^2) ds = [g sqrt(1 + g^2) + asinh(g)] / (2 g')``.
        """
        s = np.asarray(s, dtype=float)
        pieces = self._profile
        def prim(g):  # integral of sqrt(1 + g^2) dg
            return 0.5 * (g * np.sqrt(1.0 + g * g) + np.arcsinh(g))
        base, acc = [0.0], 0.0  # the distance at each piece's reference point (the piece before: the first start)
        for p in pieces[1:-1]:
            base.append(acc)
            g0, g1 = p.gradient_start_permille / 1000.0, p.gradient_end_permille / 1000.0
            acc += (prim(g1) - prim(g0)) / ((g1 - g0) / p.length_m) if g1 != g0 else p.length_m * math.sqrt(1.0 + g0 * g0)
        base.append(acc)
        idx, u = self._locate(pieces, s)
        g0 = np.array([p.gradient_start_permille for p in pieces])[idx] / 1000.0
        rate = self.vertical_curvature_per_m(s)
        g = g0 + rate * u
        with np.errstate(divide="ignore", invalid="ignore"):
            curved = (prim(g) - prim(g0)) / np.where(rate != 0.0, rate, 1.0)
        return np.array(base)[idx] + np.where(rate != 0.0, curved, u * np.sqrt(1.0 + g0 * g0))

    # ------------------------------------------------------------------ vehicle
    def gravity_track_frame_m_per_s2(self, s: ArrayLike,
                                     gravity_m_per_s2: float = STANDARD_GRAVITY_M_PER_S2) -> tuple[NDArray, NDArray, NDArray]:
        """Gravity in the track frame at ``s`` (x along the track rising with ``s``, y to the left in the
        canted track plane, z normal to it, up): ``(-g sin(theta), g cos(theta) sin(phi), -g cos(theta) cos(phi))``.

        ``theta = atan(gradient / 1000)``, ``phi`` the cant angle: a positive cant (the right rail
        raised, a left curve) tilts the plane down to the left, so gravity pulls towards +y, the
        inside of the curve. On the default track this is the simulation's tilted gravity
        (``-g sin(theta)`` along x, ``-g cos(theta)`` along z; docs/model.md, "Frames, signs and numbering").
        """
        theta = self.gradient_rad(s)
        phi = self.cant_angle_rad(s)
        g = gravity_m_per_s2
        return -g * np.sin(theta), g * np.cos(theta) * np.sin(phi), -g * np.cos(theta) * np.cos(phi)

    def _curving_terms(self, s: ArrayLike, speed_m_per_s: ArrayLike) -> tuple[NDArray, NDArray, NDArray, NDArray]:
        """``v_h^2 kappa`` (horizontal speed ``v cos(theta)``), ``g cos(theta)``, ``sin(phi)``, ``cos(theta)``."""
        v = np.asarray(speed_m_per_s, dtype=float)
        cos_t = np.cos(self.gradient_rad(s))
        vh = v * cos_t
        return vh * vh * self.curvature_per_m(s), STANDARD_GRAVITY_M_PER_S2 * cos_t, self.cant_m(s) / self.limits.rail_centre_distance_m, cos_t

    def lateral_acceleration_m_per_s2(self, s: ArrayLike, speed_m_per_s: ArrayLike, exact: bool = False) -> NDArray:
        """Uncompensated lateral acceleration at ``s`` (m/s^2, signed towards the left: a left curve
        with cant deficiency gives > 0) for the speed ``v`` along the track.

        ``v_h^2 kappa - g cos(theta) h / s_0`` with the horizontal speed ``v_h = v cos(theta)``
        (the curvature is the plan's) and the gravity normal to the inclined track; ``exact``:
        ``v_h^2 kappa cos(phi) - g cos(theta) sin(phi)`` in the canted plane
        (:func:`steady_curving_track_forces_n` over the mass). On level track these are the
        closed forms of :func:`uncompensated_lateral_acceleration_m_per_s2`.
        """
        centripetal, g, sin_phi, _ = self._curving_terms(s, speed_m_per_s)
        if exact:
            return centripetal * np.sqrt(1.0 - sin_phi * sin_phi) - g * sin_phi
        return centripetal - g * sin_phi

    def cant_deficiency_m(self, s: ArrayLike, speed_m_per_s: ArrayLike) -> NDArray:
        """Cant deficiency at ``s`` (m, signed as the curvature): ``s_0 v_h^2 kappa / (g cos(theta)) - h``
        (level track: :func:`cant_deficiency_m`)."""
        centripetal, g, _, _ = self._curving_terms(s, speed_m_per_s)
        return self.limits.rail_centre_distance_m * centripetal / g - self.cant_m(s)

    def equilibrium_speed_m_per_s(self, s: ArrayLike) -> NDArray:
        """Speed along the track at which the cant balances the curve (small-angle form: ``v_h^2 kappa =
        g cos(theta) h / s_0``; m/s; inf on a straight with no cant, nan with cant against the curve)."""
        _, g, sin_phi, cos_t = self._curving_terms(s, 0.0)
        k = self.curvature_per_m(s)
        with np.errstate(divide="ignore", invalid="ignore"):
            v2 = g * sin_phi / (k * cos_t * cos_t)
        return np.where(k == 0.0, np.where(sin_phi == 0.0, np.inf, np.nan), np.where(v2 >= 0.0, np.sqrt(np.abs(v2)), np.nan))


# ================================================================================ parsing
class _Where:
    """Names a row in errors: a scenario table row or a CSV line."""

    def __init__(self, file: str | None, key: str, label: str):
        self.file, self.key, self.label = file, key, label

    def error(self, row: int, kind: str, field: str | None, message: str) -> ScenarioError:
        what = f"{self.label} {row}" + (f" ({kind})" if kind else "") + (f", {field}" if field else "")
        return ScenarioError(f"{what}: {message}", self.file, self.key)


def _number(row: dict, name: str, where: _Where, i: int, kind: str, *, default: float | None = None) -> float | None:
    if name not in row or row[name] is None or row[name] == "":
        return default
    v = row[name]
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        raise where.error(i, kind, name, f"expected a number, got {v!r}")
    if math.isnan(v):
        raise where.error(i, kind, name, "expected a number, got nan")
    return float(v)


def parse_alignment(rows: Sequence[dict[str, Any]], limits: AlignmentLimits, *, file: str | None = None,
                    key: str = "track.alignment", label: str = "segment", require_start: bool = False) -> Alignment:
    """Validate alignment rows (dicts with :data:`SEGMENT_KEYS`) and build the :class:`Alignment`.

    Parameters
    ----------
    rows
        One dict per segment, in chainage order within each layer (plan, profile).
    limits
        The line limits (minimum radius, maximum cant) and defaults.
    file, key, label
        Named in errors: the file, the dotted scenario key and what a row is called.
    require_start
        Every row must give ``start_m`` (a CSV file: so gaps and overlaps show).

    Raises
    ------
    ScenarioError
        An unknown type or key, a missing or out-of-range value, a gap or an overlap between
        segments, a radius below ``limits.min_curve_radius_m``, a cant above
        ``limits.max_cant_m``, a transition whose given ends differ from its neighbours, a cant
        or gradient change without a transition or vertical curve, layers of different lengths.
    """
    where = _Where(file, key, label)
    plan_rows: list[tuple[int, dict]] = []
    prof_rows: list[tuple[int, dict]] = []
    for n, row in enumerate(rows, start=1):
        if not isinstance(row, dict):
            raise where.error(n, "", None, f"expected a table of segment keys, got {row!r}")
        i = int(row.get("_line", n))  # a CSV row is named by its file line
        kind = row.get("type")
        if kind not in SEGMENT_KEYS:
            close = difflib.get_close_matches(str(kind), list(SEGMENT_KEYS), n=1)
            hint = f" (did you mean '{close[0]}'?)" if close else ""
            raise where.error(i, "", "type", f"expected one of {', '.join(SEGMENT_KEYS)}, got {kind!r}{hint}")
        allowed = ("type", "start_m") + SEGMENT_KEYS[kind]
        for name, value in row.items():
            if name not in allowed and name != "_line":
                if value is None or value == "":
                    continue
                if name in _ALL_KEYS:
                    raise where.error(i, kind, name, f"not a key of a {kind} segment; expected {', '.join(allowed[1:])}")
                close = difflib.get_close_matches(name, list(_ALL_KEYS), n=1)
                hint = f" (did you mean '{close[0]}'?)" if close else ""
                raise where.error(i, kind, name, f"unknown key{hint}; expected {', '.join(allowed[1:])}")
        for name in _REQUIRED[kind] + (("start_m",) if require_start else ()):
            if _number(row, name, where, i, kind) is None:
                raise where.error(i, kind, name, "missing: expected a number")
        (plan_rows if kind in PLAN_TYPES else prof_rows).append((i, row))

    starts = [_number(r, "start_m", where, i, r["type"]) for i, r in plan_rows[:1] + prof_rows[:1]]
    starts = [s for s in starts if s is not None]
    origin = starts[0] if starts else 0.0
    if len(starts) == 2 and abs(starts[0] - starts[1]) > POSITION_TOLERANCE_M:
        i = prof_rows[0][0]
        raise where.error(i, prof_rows[0][1]["type"], "start_m", f"expected the profile to start where the plan starts "
                          f"({starts[0]:g} m), got {starts[1]:g} m")
    plan = _parse_plan(plan_rows, limits, where, origin)
    profile = _parse_profile(prof_rows, limits, where, origin)
    if plan and profile and abs(plan[-1].end_m - profile[-1].end_m) > POSITION_TOLERANCE_M:
        i, r = prof_rows[-1]
        raise where.error(i, r["type"], "length_m", f"expected the profile to end where the plan ends ({plan[-1].end_m:g} m), "
                          f"got {profile[-1].end_m:g} m")
    return Alignment(plan, profile, limits, origin)


def _check_position(i: int, kind: str, row: dict, where: _Where, expected: float, first: bool) -> None:
    start = _number(row, "start_m", where, i, kind)
    if start is None or first:
        return
    if start > expected + POSITION_TOLERANCE_M:
        raise where.error(i, kind, "start_m", f"gap: the previous segment ends at {expected:g} m, this one starts at {start:g} m")
    if start < expected - POSITION_TOLERANCE_M:
        raise where.error(i, kind, "start_m", f"overlap: the previous segment ends at {expected:g} m, this one starts at {start:g} m")


def _length(i: int, kind: str, row: dict, where: _Where) -> float | None:
    length = _number(row, "length_m", where, i, kind)
    if length is not None and not length > 0:
        raise where.error(i, kind, "length_m", f"expected a length > 0 m, got {length:g}")
    return length


def _parse_plan(rows: list[tuple[int, dict]], limits: AlignmentLimits, where: _Where, origin: float) -> list[PlanSegment]:
    # first pass: the state (curvature, cant, widening) each non-transition segment imposes
    fixed: list[tuple[float, float, float] | None] = []
    for i, row in rows:
        kind = row["type"]
        if kind == "straight":
            fixed.append((0.0, 0.0, 0.0))
        elif kind == "curve":
            radius = _number(row, "radius_m", where, i, kind)
            if not math.isfinite(radius) or radius == 0.0:
                raise where.error(i, kind, "radius_m", f"expected a finite non-zero radius (m, positive to the left), got {radius:g}")
            if abs(radius) < limits.min_curve_radius_m:
                raise where.error(i, kind, "radius_m", f"expected a radius of at least the line's minimum "
                                  f"track.min_curve_radius_m = {limits.min_curve_radius_m:g} m, got {abs(radius):g} m")
            cant = _number(row, "cant_m", where, i, kind, default=0.0)
            if cant < 0:
                raise where.error(i, kind, "cant_m", f"expected a cant >= 0 m (it raises the outer rail), got {cant:g}")
            if cant > limits.max_cant_m:
                raise where.error(i, kind, "cant_m", f"expected a cant of at most track.max_cant_m = {limits.max_cant_m:g} m, "
                                  f"got {cant:g} m")
            widening = _number(row, "gauge_widening_m", where, i, kind, default=0.0)
            if not 0.0 <= widening <= 0.05:
                raise where.error(i, kind, "gauge_widening_m", f"expected a gauge widening of 0 to 0.05 m, got {widening:g}")
            fixed.append((1.0 / radius, math.copysign(cant, radius), widening))
        else:
            fixed.append(None)
    segs: list[PlanSegment] = []
    pos = origin
    for n, (i, row) in enumerate(rows):
        kind = row["type"]
        _check_position(i, kind, row, where, pos, first=n == 0)
        length = _length(i, kind, row, where)
        if kind == "transition":
            before = fixed[n - 1] if n > 0 else (0.0, 0.0, 0.0)
            after = fixed[n + 1] if n + 1 < len(rows) else (0.0, 0.0, 0.0)
            if before is None or after is None:
                raise where.error(i, kind, None, "expected a straight or a curve on each side of a transition")
            for name, value, side, what in (("radius_start_m", before[0], "previous", "curvature"),
                                            ("radius_end_m", after[0], "next", "curvature")):
                given = _number(row, name, where, i, kind)
                if given is not None:
                    k = 0.0 if math.isinf(given) else (math.inf if given == 0 else 1.0 / given)
                    if abs(k - value) > CURVATURE_TOLERANCE_PER_M:
                        raise where.error(i, kind, name, f"expected the {what} of the {side} segment "
                                          f"(radius {_radius_text(value)}), got radius {given:g} m")
            for name, value, side in (("cant_start_m", before[1], "previous"), ("cant_end_m", after[1], "next")):
                given = _number(row, name, where, i, kind)
                if given is not None and abs(abs(given) - abs(value)) > CANT_TOLERANCE_M:
                    raise where.error(i, kind, name, f"expected the cant of the {side} segment ({abs(value):g} m), got {given:g} m")
            segs.append(PlanSegment(kind, pos, length, before[0], after[0], before[1], after[1], before[2], after[2]))
        else:
            k, h, w = fixed[n]
            if segs and abs(segs[-1].cant_end_m - h) > CANT_TOLERANCE_M:
                raise where.error(i, kind, "cant_m" if kind == "curve" else None,
                                  f"the cant changes from {segs[-1].cant_end_m:g} m to {h:g} m at {pos:g} m: a cant change "
                                  "needs a transition segment")
            segs.append(PlanSegment(kind, pos, length, k, k, h, h, w, w))
        pos += length
    return segs


def _radius_text(k: float) -> str:
    return "inf (straight)" if k == 0.0 else f"{1.0 / k:g} m"


def _parse_profile(rows: list[tuple[int, dict]], limits: AlignmentLimits, where: _Where, origin: float) -> list[ProfileSegment]:
    grads: list[float | None] = []
    for i, row in rows:
        kind = row["type"]
        if kind == "gradient":
            g = _number(row, "gradient_permille", where, i, kind)
            if abs(g) > 480.0:
                raise where.error(i, kind, "gradient_permille", f"expected a gradient of -480 to 480 per mille "
                                  f"(the steepest rack line), got {g:g}")
            grads.append(g)
        else:
            grads.append(None)
    segs: list[ProfileSegment] = []
    pos = origin
    for n, (i, row) in enumerate(rows):
        kind = row["type"]
        _check_position(i, kind, row, where, pos, first=n == 0)
        length = _length(i, kind, row, where)
        if kind == "gradient":
            g = grads[n]
            if segs and abs(segs[-1].gradient_end_permille - g) > GRADIENT_TOLERANCE_PERMILLE:
                raise where.error(i, kind, "gradient_permille", f"the gradient changes from {segs[-1].gradient_end_permille:g} to "
                                  f"{g:g} per mille at {pos:g} m: a gradient change needs a vertical_curve segment")
            segs.append(ProfileSegment(kind, pos, length, g, g))
        else:
            radius = _number(row, "radius_m", where, i, kind)
            if not math.isfinite(radius) or radius == 0.0:
                raise where.error(i, kind, "radius_m", f"expected a finite non-zero radius (m, positive in a sag), got {radius:g}")
            g0 = segs[-1].gradient_end_permille if segs else limits.default_gradient_permille
            g1 = grads[n + 1] if n + 1 < len(rows) else None
            if n + 1 < len(rows) and g1 is None:
                raise where.error(i, kind, None, "expected a gradient segment after a vertical curve")
            if length is None:
                if g1 is None:
                    raise where.error(i, kind, "length_m", "missing: a vertical curve that ends the profile needs its length")
                length = radius * (g1 - g0) / 1000.0
                if not length > 0:
                    raise where.error(i, kind, "radius_m", f"the gradient goes from {g0:g} to {g1:g} per mille: expected a radius "
                                      f"of sign {'+' if g1 > g0 else '-'} (positive in a sag), got {radius:g} m")
            end = g0 + 1000.0 * length / radius
            if g1 is not None and abs(end - g1) > GRADIENT_TOLERANCE_PERMILLE:
                raise where.error(i, kind, "length_m", f"the curve ends at {end:g} per mille, the next gradient is {g1:g}: "
                                  f"expected length_m = radius_m (g1 - g0) / 1000 = {radius * (g1 - g0) / 1000.0:g} m "
                                  "(or leave it out)")
            segs.append(ProfileSegment(kind, pos, length, g0, end if g1 is None else g1))
        pos += length
    return segs


def read_alignment_csv(path: str | Path) -> list[dict[str, Any]]:
    """Rows of an alignment CSV file: a header of segment keys (:data:`SEGMENT_KEYS`, ``type``,
    ``start_m``), one segment per line, ``#`` comment lines, empty cells for keys not given.

    Raises
    ------
    ScenarioError
        An unreadable file, a missing header or a cell that is not a number (naming the file
        and line).
    """
    path = Path(path)
    try:
        text = path.read_text()
    except (OSError, UnicodeDecodeError) as exc:
        raise ScenarioError(f"cannot read the alignment file: {exc}", str(path), "track.alignment_file") from None
    lines = [(n, line) for n, line in enumerate(text.splitlines(), start=1) if line.strip() and not line.lstrip().startswith("#")]
    if not lines:
        raise ScenarioError("expected a header line of segment keys (type, start_m, length_m, ...)", str(path), "track.alignment_file")
    reader = list(csv.reader([line for _n, line in lines]))
    header = [h.strip() for h in reader[0]]
    if "type" not in header:
        raise ScenarioError(f"line {lines[0][0]}: expected a header with the column 'type', got {', '.join(header)}",
                            str(path), "track.alignment_file")
    rows = []  # each row carries its file line as "_line" (named in errors)
    for (n, _line), cells in zip(lines[1:], reader[1:]):
        if len(cells) > len(header):
            raise ScenarioError(f"line {n}: {len(cells)} cells, the header has {len(header)}", str(path), "track.alignment_file")
        row: dict[str, Any] = {"_line": n}
        for name, cell in zip(header, cells):
            cell = cell.strip()
            if name == "type" or cell == "":
                row[name] = cell
                continue
            try:
                row[name] = float(cell)
            except ValueError:
                raise ScenarioError(f"line {n}, {name}: expected a number, got '{cell}'", str(path), "track.alignment_file") from None
        rows.append(row)
    return rows


def alignment_from_scenario(scenario: Any, origin: str | None = None) -> Alignment:
    """The validated :class:`Alignment` of a scenario (``track.alignment`` or ``track.alignment_file``).

    Parameters
    ----------
    scenario
        A :class:`rackfem.scenario.parameters.Scenario`.
    origin
        The scenario file, named in errors of the ``track.alignment`` table.

    Raises
    ------
    ScenarioError
        Both the table and a file given, or any error of :func:`parse_alignment` (naming the
        scenario file and ``track.alignment``, or the CSV file and its line).
    """
    t = scenario.track
    limits = AlignmentLimits(min_curve_radius_m=t.min_curve_radius_m, max_cant_m=t.max_cant_m,
                             rail_centre_distance_m=t.rail_centre_distance_m, gauge_m=t.gauge_m,
                             default_gradient_permille=t.gradient_permille)
    if t.alignment and t.alignment_file:
        raise ScenarioError("expected the alignment as a table or as a file, not both (track.alignment_file is set too)",
                            origin, "track.alignment")
    if t.alignment_file:
        return parse_alignment(read_alignment_csv(t.alignment_file), limits, file=t.alignment_file, key="track.alignment_file",
                               label="line", require_start=True)
    return parse_alignment([dict(r) for r in t.alignment], limits, file=origin, key="track.alignment")


def check_alignment(scenario: Any, origin: str | None = None) -> Alignment:
    """Validate the scenario's alignment (called by the scenario loader) and return it.

    The simulation uses the profile and the plan (:mod:`rackfem.simulation.alignment_loads`,
    docs/model.md "Curves" and "Curve transitions").

    Raises
    ------
    ScenarioError
        See :func:`alignment_from_scenario`.
    """
    return alignment_from_scenario(scenario, origin)
