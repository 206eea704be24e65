"""Rack-specific running safety: climb-out of the pinion, tooth engagement, tooth force, Y/Q, dQ/Q.

Pure functions on numpy arrays, plus :func:`rack_safety_indices`, which assembles every index
from a :class:`rackfem.results.file.Result` and its scenario. Definitions, sources and the
acceptance limits used are in ``docs/model.md``, section "Rack-specific safety indices"; the
short form follows.

Climb-out (anti-lifting) safety of the pinion
---------------------------------------------
The rack flank is a straight line inclined by the pressure angle ``alpha`` from the normal to
the pitch line (Strub: ``alpha = atan(1/4)``, :class:`rackfem.gear.strub.StrubGeometry`). The
normal tooth force ``F_n`` of the rack on the pinion has the component ``F_n sin(alpha)``
away from the rack (lifting) whichever flank carries it (``rackfem.gear.mesh_force``:
``F_z = sin(alpha) (F_1 + F_2)``). Tooth friction ``mu F_n`` acts along the flank, whose
direction is ``cos(alpha)`` from the pitch line, so its lifting part is ``+- mu F_n cos(alpha)``::

    F_lift = F_n (sin(alpha) + s mu cos(alpha)),    s = sign(omega * x_c)

Sign ``s`` (derived here). Track frame ``x`` uphill, ``z`` up, pinion rotation ``omega`` about
``+y`` (positive rolling uphill). The pitch point ``P`` is the instantaneous centre of the
pinion on the rack, so the pinion's material point at the contact ``C = P + (x_c, z_c)`` moves
relative to the rack with ``v = omega (z_c, -x_c)``: its vertical sliding velocity is
``-omega x_c``. Friction on the pinion opposes it: ``+mu F_n cos(alpha) sign(omega x_c)``
vertically. A tooth entering mesh meets the rack on the side the pinion rolls towards
(uphill of ``P`` when driving or braking uphill, ``omega > 0``; downhill of ``P`` when running
downhill, ``omega < 0``), so ``omega x_c > 0`` exactly during the *approach* (start of contact
to the pitch point) and ``< 0`` during the *recess*, on either flank:

* driving uphill (driving flank, ``omega > 0``): approach above and uphill of ``P``, ``s = +1``;
  recess below and downhill of ``P``, ``s = -1``;
* braking downhill (the rack holds the train back: the same flank, ``omega < 0``): approach
  below and downhill of ``P``, ``s = +1``; recess above, ``s = -1``.

Friction lifts the pinion in the approach and holds it down in the recess (the classical
reversal of tooth friction at the pitch point, e.g. Niemann & Winter, *Maschinenelemente II*,
Sec. 21). The recorded mesh force does not tell where each pair is on its path, so the result
assembly takes ``s = +1`` for the whole tooth force (an upper bound).

The *hold-down force* is the vertical load that the pinion's mount carries without the mesh:
the wheel normal forces of the mount (the pinion's wheelset, or all wheels of its bogie) plus
the mesh's own vertical force on the pinion (``F_z``, frictionless in the model) plus any
hold-down device (rack clamps: the Strub rail-head jaws). The pinion lifts its mount off the
rails when ``F_lift`` exceeds it, so::

    S = F_hold / F_lift  (safety),    M = F_hold - F_lift  (margin, N)

This is the force balance behind the climb-out limit of rack railways (the vehicle weight holds
the pinion in the rack against the lifting tooth force; on steep lines the Strub rail-head
clamps or horizontal pinions take over: de.wikipedia "Zahnradbahn", note on the tooth forces;
railML 2 ``rackTraction`` on the Strub safety jaws). No primary source giving a required value of
``S`` was found here (the Swiss rules for rack railways were not available): the limit used,
``safety.min_climb_out_safety``, is a documented assumption (``docs/model.md``).

Tooth engagement depth
----------------------
Working depth ``h_w = (h_a,pinion + h_a,rack) m`` (pinion tip ``h_a,pinion m`` below, rack tip
``h_a,rack m`` above the rack pitch line at nominal mesh, any profile shift included). With the
pinion lifted by ``dz`` (centre distance above nominal, ``delta_a`` of ``rackfem.gear.mesh_force``)
the engagement is ``h_w - dz``. The lift shortens the approach ``g_f = ((h_a,rack - x) m - dz) /
sin(alpha)`` (the recess is fixed by the pinion tip) and so the contact ratio; the engagement
limit is the depth at which the contact ratio falls to ``safety.min_contact_ratio`` (1: below
it the mesh loses continuous contact and the teeth meet tip-first).

Y/Q and dQ/Q (EN 14363)
-----------------------
Nadal's limit for flange climbing ``(Y/Q)_lim = (tan(gamma) - mu) / (1 + mu tan(gamma))``
(flange angle ``gamma``, flange friction ``mu``; EN 14363 uses ``gamma = 70 deg``,
``mu = 0.36``: 1.20 for the twisted-track test). On-track running safety: ``(Y/Q)_2m <= 0.8``
for curve radii of 250 m and more, the forces low-pass filtered at 20 Hz, Y/Q averaged over a
2 m sliding window of track, sampled every 0.5 m, the 0.15 % and 99.85 % percentiles assessed
(EN 14363 / UIC 518 processing, as tabulated in the GENSYS course notes on UIC 518 tests).
Wheel unloading ``dQ/Q = (Q_0 - Q) / Q_0 <= 0.6`` is the EN 14363 twisted-track limit
(quasi-static), applied here to the 20 Hz low-passed running forces for information. Not
implemented: the EN 14363 test-zone statistics (section classes, the one- and two-dimensional
statistical methods), the track-shift force ``sum Y`` and the limits for radii below 250 m. The
printed standard was not available: limits and processing are as quoted in UIC 518 / EN 14363
summaries.
"""

from __future__ import annotations

import json
import logging
import math
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy import signal as sps

from rackfem.gear.strub import StrubGeometry

logger = logging.getLogger(__name__)

__all__ = [
    "friction_sign",
    "lift_factor",
    "lift_force_n",
    "hold_down_force_n",
    "climb_out_safety",
    "climb_out_margin_n",
    "working_depth_m",
    "engagement_depth_m",
    "contact_ratio_at_lift",
    "lift_at_contact_ratio_m",
    "engagement_limit_m",
    "tooth_force_utilisation",
    "nadal_limit",
    "sliding_mean_over_distance",
    "y_over_q_en14363",
    "dq_over_q",
    "mount_wheels",
    "rack_safety_indices",
    "PINION_LIFT_SIGNAL",
    "EN14363_Y_OVER_Q_WINDOW_M",
    "EN14363_Y_OVER_Q_STEP_M",
    "EN14363_LOWPASS_HZ",
    "EN14363_PERCENTILES",
    "MOVING_SPEED_M_PER_S",
]

#: The signal with the pinion centre's distance from the rack above nominal (m, ``delta_a`` of
#: ``rackfem.gear.mesh_force``): not recorded by the simulation yet (docs/model.md).
PINION_LIFT_SIGNAL = "pinion_lift"
#: EN 14363 Y/Q processing: sliding-mean window (m of track), sampling step (m), force low-pass
#: cut-off (Hz) and the assessed percentiles (per cent).
EN14363_Y_OVER_Q_WINDOW_M = 2.0
EN14363_Y_OVER_Q_STEP_M = 0.5
EN14363_LOWPASS_HZ = 20.0
EN14363_PERCENTILES = (0.15, 99.85)
#: Below this speed (m/s) a sample is taken as standstill and left out of the Y/Q windows.
MOVING_SPEED_M_PER_S = 1e-3


# ================================================================================ climb-out
def friction_sign(contact_offset_x_m: ArrayLike, pinion_rotation_rate_rad_per_s: ArrayLike) -> NDArray:
    """Sign of the vertical friction force on the pinion tooth (+1 lifts, -1 holds down).

    ``s = sign(omega * x_c)`` (module docstring): +1 in the approach, -1 in the recess, 0 at
    the pitch point or at standstill (no sliding: the friction is then undetermined, and a
    static check should take +1).

    Parameters
    ----------
    contact_offset_x_m
        Position of the contact point along the track relative to the pitch point, m (uphill +).
    pinion_rotation_rate_rad_per_s
        Pinion angular velocity about the axle (+y), rad/s (positive rolling uphill).
    """
    return np.sign(np.asarray(pinion_rotation_rate_rad_per_s, dtype=float) * np.asarray(contact_offset_x_m, dtype=float))


def lift_factor(pressure_angle_rad: float, friction_coefficient: float, friction_sign: ArrayLike = 1.0) -> NDArray:
    """Lifting force per unit normal tooth force, ``sin(alpha) + s mu cos(alpha)`` (module docstring).

    Parameters
    ----------
    pressure_angle_rad
        Flank (pressure) angle ``alpha`` of the rack, rad.
    friction_coefficient
        Tooth friction coefficient ``mu`` (>= 0).
    friction_sign
        ``s``: +1 approach (friction lifts), -1 recess (friction holds down); see :func:`friction_sign`.
    """
    if friction_coefficient < 0:
        raise ValueError(f"friction_coefficient must be >= 0, got {friction_coefficient}")
    s = np.asarray(friction_sign, dtype=float)
    return math.sin(pressure_angle_rad) + s * friction_coefficient * math.cos(pressure_angle_rad)


def lift_force_n(normal_force_n: ArrayLike, pressure_angle_rad: float, friction_coefficient: float,
                 friction_sign: ArrayLike = 1.0) -> NDArray:
    """Lifting component of the tooth force on the pinion, ``F_n (sin(alpha) + s mu cos(alpha))``, N.

    Parameters
    ----------
    normal_force_n
        Normal tooth force ``F_n`` (>= 0; separated flanks give 0), N.
    pressure_angle_rad, friction_coefficient, friction_sign
        See :func:`lift_factor`.

    Returns
    -------
    ndarray
        ``F_lift`` (N); negative values (friction holding down more than the flank lifts) are kept.
    """
    fn = np.maximum(np.asarray(normal_force_n, dtype=float), 0.0)
    return fn * lift_factor(pressure_angle_rad, friction_coefficient, friction_sign)


def hold_down_force_n(mount_wheel_normal_forces_n: ArrayLike, mesh_force_z_n: ArrayLike,
                      device_force_n: float = 0.0) -> NDArray:
    """Vertical load that holds the pinion's mount down without the mesh, N.

    ``F_hold = sum(Q_mount) + F_z,mesh + F_device``: the wheel normal forces of the mount (its
    wheelset, or every wheel of its bogie), plus the vertical mesh force on the pinion that
    those wheel forces already carry (``F_z = sin(alpha) (F_1 + F_2)`` in the frictionless mesh
    model), plus a hold-down device (rack clamps).

    Parameters
    ----------
    mount_wheel_normal_forces_n
        Wheel normal forces of the mount, shape (n_samples, n_wheels) or (n_wheels,), N.
    mesh_force_z_n
        Vertical mesh force on the pinion (away from the rack +), shape (n_samples,) or scalar, N.
    device_force_n
        Hold-down capacity of a device acting on the mount (rack clamps), N (>= 0).
    """
    q = np.asarray(mount_wheel_normal_forces_n, dtype=float)
    return np.sum(q, axis=-1) + np.asarray(mesh_force_z_n, dtype=float) + float(device_force_n)


def climb_out_safety(hold_down_force_n: ArrayLike, lift_force_n: ArrayLike) -> NDArray:
    """Climb-out safety ``S = F_hold / F_lift`` (inf where nothing lifts, ``F_lift <= 0``).

    ``S <= 1``: the tooth force lifts the mount off the rails (module docstring).
    """
    hold = np.asarray(hold_down_force_n, dtype=float)
    lift = np.asarray(lift_force_n, dtype=float)
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.where(lift > 0.0, hold / np.where(lift > 0.0, lift, 1.0), np.inf)


def climb_out_margin_n(hold_down_force_n: ArrayLike, lift_force_n: ArrayLike) -> NDArray:
    """Climb-out margin ``M = F_hold - F_lift``, N (negative: the mount lifts)."""
    return np.asarray(hold_down_force_n, dtype=float) - np.asarray(lift_force_n, dtype=float)


# ================================================================================ engagement
def working_depth_m(geometry: StrubGeometry) -> float:
    """Nominal engagement (working) depth ``(h_a,pinion + h_a,rack) m``, m.

    At nominal mesh the pinion centre is ``r + x m`` above the rack pitch line and its tip radius
    is ``r + (h_a,pinion + x) m``: the tip lies ``h_a,pinion m`` below the pitch line whatever
    the profile shift ``x``; the rack tip lies ``h_a,rack m`` above it.
    """
    return (geometry.pinion_addendum_coefficient + geometry.rack_addendum_coefficient) * geometry.module_m


def engagement_depth_m(lift_m: ArrayLike, geometry: StrubGeometry) -> NDArray:
    """Tooth engagement depth ``h_w - dz`` for a pinion lift ``dz`` (m, away from the rack +)."""
    return working_depth_m(geometry) - np.asarray(lift_m, dtype=float)


def contact_ratio_at_lift(geometry: StrubGeometry, lift_m: ArrayLike, path_mode: str = "nominal") -> NDArray:
    """Transverse contact ratio with the pinion lifted by ``dz`` (m).

    Approach ``g_f = ((h_a,rack - x) m - dz) / sin(alpha)`` (limited at the base-circle tangent
    point ``r sin(alpha)`` with ``path_mode = "involute"``, and at 0), recess ``g_a`` unchanged
    (set by the pinion tip circle), ratio ``(g_f + g_a) / p_b``
    (:class:`rackfem.gear.strub.StrubGeometry` for ``dz = 0``).
    """
    if path_mode not in ("nominal", "involute"):
        raise ValueError(f"path_mode must be 'nominal' or 'involute', got {path_mode!r}")
    g = geometry
    dz = np.asarray(lift_m, dtype=float)
    g_f = ((g.rack_addendum_coefficient - g.pinion_profile_shift_coefficient) * g.module_m - dz) / math.sin(g.pressure_angle_rad)
    if path_mode == "involute":
        g_f = np.minimum(g_f, g.interference_limit_m)
    return (np.maximum(g_f, 0.0) + g.recess_length_m) / g.base_pitch_m


def lift_at_contact_ratio_m(geometry: StrubGeometry, contact_ratio: float = 1.0) -> float:
    """Pinion lift (m) at which the contact ratio falls to ``contact_ratio`` (inverse of
    :func:`contact_ratio_at_lift`, nominal path; the involute-limited path gives the same lift
    as long as the approach left at that lift is shorter than ``r sin(alpha)``)."""
    g = geometry
    g_f_needed = contact_ratio * g.base_pitch_m - g.recess_length_m
    g_f0 = (g.rack_addendum_coefficient - g.pinion_profile_shift_coefficient) * g.module_m / math.sin(g.pressure_angle_rad)
    return max(0.0, (g_f0 - max(g_f_needed, 0.0)) * math.sin(g.pressure_angle_rad))


def engagement_limit_m(geometry: StrubGeometry, min_contact_ratio: float = 1.0) -> float:
    """Smallest admissible engagement depth (m): the depth at which the contact ratio reaches
    ``min_contact_ratio`` (module docstring)."""
    return working_depth_m(geometry) - lift_at_contact_ratio_m(geometry, min_contact_ratio)


def tooth_force_utilisation(normal_force_n: ArrayLike, rated_force_n: float) -> float:
    """Largest normal tooth force over the rack's rated force (-); > 1 exceeds the rating."""
    if not rated_force_n > 0:
        raise ValueError(f"rated_force_n must be > 0, got {rated_force_n}")
    return float(np.max(np.asarray(normal_force_n, dtype=float))) / float(rated_force_n)


# ================================================================================ Y/Q, dQ/Q
def nadal_limit(flange_angle_rad: float, friction_coefficient: float) -> float:
    """Nadal's flange-climbing limit ``(tan(gamma) - mu) / (1 + mu tan(gamma))`` (-).

    Parameters
    ----------
    flange_angle_rad
        Flange contact angle ``gamma`` (from the horizontal), rad.
    friction_coefficient
        Friction ``mu`` at the flange contact.
    """
    t = math.tan(flange_angle_rad)
    return (t - friction_coefficient) / (1.0 + friction_coefficient * t)


def _lowpass(x: NDArray, fs_hz: float, cutoff_hz: float | None) -> NDArray:
    """4th-order Butterworth, zero phase (as ``rackfem.analysis.comfort``), padded by three periods."""
    if cutoff_hz is None or cutoff_hz >= 0.5 * fs_hz or x.shape[0] < 16:
        return x
    sos = sps.butter(4, cutoff_hz, fs=fs_hz, output="sos")
    padlen = min(x.shape[0] - 1, int(math.ceil(3.0 * fs_hz / cutoff_hz)))
    return sps.sosfiltfilt(sos, x, axis=0, padlen=padlen)


def sliding_mean_over_distance(values: ArrayLike, distance_m: ArrayLike, window_m: float = EN14363_Y_OVER_Q_WINDOW_M,
                               step_m: float = EN14363_Y_OVER_Q_STEP_M) -> tuple[NDArray, NDArray]:
    """Mean of ``values`` over a sliding window of track, sampled every ``step_m``.

    The mean over ``[s - w/2, s + w/2]`` is the integral of the piecewise-linear signal over
    distance divided by ``w`` (trapezoidal cumulative integral, linear interpolation at the
    window ends): exact for a signal linear between samples, any sample spacing in distance.

    Parameters
    ----------
    values
        Signal, shape (n_samples,) or (n_samples, n_channels).
    distance_m
        Travelled distance at each sample, m, strictly increasing.
    window_m, step_m
        Window length and output step, m (EN 14363: 2 m and 0.5 m).

    Returns
    -------
    centres_m, means
        Window centres (every ``step_m`` from ``s_0 + w/2`` to ``s_end - w/2``) and the means,
        shape (n_windows,) or (n_windows, n_channels); empty when the record is shorter than
        one window.
    """
    v = np.asarray(values, dtype=float)
    s = np.asarray(distance_m, dtype=float)
    if s.ndim != 1 or s.shape[0] != v.shape[0]:
        raise ValueError("distance_m must be 1-D with one value per sample")
    if np.any(np.diff(s) <= 0):
        raise ValueError("distance_m must increase strictly (the train must move)")
    if not window_m > 0 or not step_m > 0:
        raise ValueError("window_m and step_m must be > 0")
    v2 = v.reshape(v.shape[0], -1)
    ds = np.diff(s)[:, None]
    cum = np.vstack([np.zeros((1, v2.shape[1])), np.cumsum(0.5 * (v2[1:] + v2[:-1]) * ds, axis=0)])
    first, last = s[0] + 0.5 * window_m, s[-1] - 0.5 * window_m
    if last < first - 1e-12:
        return np.empty(0), np.empty((0,) + v.shape[1:])
    centres = first + step_m * np.arange(int(math.floor((last - first) / step_m + 1e-9)) + 1)

    def integral(x: NDArray) -> NDArray:
        i = np.clip(np.searchsorted(s, x, side="right") - 1, 0, s.shape[0] - 2)
        frac = (x - s[i])[:, None]
        slope = (v2[i + 1] - v2[i]) / (s[i + 1] - s[i])[:, None]
        return cum[i] + v2[i] * frac + 0.5 * slope * frac * frac

    means = (integral(centres + 0.5 * window_m) - integral(centres - 0.5 * window_m)) / window_m
    return centres, means.reshape((centres.shape[0],) + v.shape[1:])


def y_over_q_en14363(lateral_force_n: ArrayLike, vertical_force_n: ArrayLike, distance_m: ArrayLike, fs_hz: float, *,
                     lowpass_hz: float | None = EN14363_LOWPASS_HZ, window_m: float = EN14363_Y_OVER_Q_WINDOW_M,
                     step_m: float = EN14363_Y_OVER_Q_STEP_M, min_vertical_force_n: float = 1.0) -> dict[str, Any]:
    """``(Y/Q)_2m`` per wheel with the EN 14363 processing (module docstring).

    Forces low-pass filtered (``lowpass_hz``), ratio ``Y / max(Q, min_vertical_force_n)``,
    sliding mean over ``window_m`` of track sampled every ``step_m``
    (:func:`sliding_mean_over_distance`).

    Parameters
    ----------
    lateral_force_n, vertical_force_n
        Wheel forces Y and Q, shape (n_samples,) or (n_samples, n_wheels), N.
    distance_m
        Travelled distance at each sample, m.
    fs_hz
        Sampling rate, Hz.

    Returns
    -------
    dict
        ``centres_m``, ``y_over_q_2m`` (windows x wheels), ``max_abs`` per wheel, ``max_abs_all``,
        ``p0015`` and ``p9985`` per wheel (0.15 / 99.85 percentiles of the sampled means;
        ``nan`` when the record holds no whole window).
    """
    y = _lowpass(np.asarray(lateral_force_n, dtype=float), fs_hz, lowpass_hz)
    q = _lowpass(np.asarray(vertical_force_n, dtype=float), fs_hz, lowpass_hz)
    ratio = y / np.maximum(q, min_vertical_force_n)
    centres, means = sliding_mean_over_distance(ratio, distance_m, window_m, step_m)
    if centres.size == 0:
        nan = np.full(ratio.shape[1:], np.nan)
        return {"centres_m": centres, "y_over_q_2m": means, "max_abs": nan, "max_abs_all": math.nan, "p0015": nan, "p9985": nan}
    lo, hi = np.percentile(means, EN14363_PERCENTILES, axis=0)
    mx = np.max(np.abs(means), axis=0)
    return {"centres_m": centres, "y_over_q_2m": means, "max_abs": mx, "max_abs_all": float(np.max(mx)), "p0015": lo, "p9985": hi}


def dq_over_q(vertical_force_n: ArrayLike, fs_hz: float, static_load_n: ArrayLike | None = None,
              lowpass_hz: float | None = EN14363_LOWPASS_HZ) -> dict[str, Any]:
    """Wheel unloading ``(Q_0 - Q) / Q_0`` per wheel (positive: unloaded).

    The maxima leave out two periods of the low-pass at each end of the record
    (:func:`rackfem.analysis.comfort.filter_interior`): there the zero-phase filter's odd
    extension pins the filtered force to the raw sample, so a maximum at a record's end would be
    the unfiltered force.

    Parameters
    ----------
    vertical_force_n
        Wheel normal forces, (n_samples,) or (n_samples, n_wheels), N.
    fs_hz
        Sampling rate, Hz.
    static_load_n
        ``Q_0`` per wheel (None: the record mean per wheel).
    lowpass_hz
        Low-pass of Q before the ratio (EN 14363: 20 Hz).

    Returns
    -------
    dict
        ``dq_over_q`` history (every sample), ``max`` per wheel and ``max_all`` (the interior).
    """
    from rackfem.analysis.comfort import filter_interior

    q = np.asarray(vertical_force_n, dtype=float)
    q0 = np.mean(q, axis=0) if static_load_n is None else np.asarray(static_load_n, dtype=float)
    dq = (q0 - _lowpass(q, fs_hz, lowpass_hz)) / q0
    mx = np.max(filter_interior(dq, fs_hz, lowpass_hz), axis=0)
    return {"dq_over_q": dq, "max": mx, "max_all": float(np.max(mx))}


def nominal_static_wheel_load_n(scenario: Any, n_wheels: int = 8) -> float:
    """The static wheel load ``Q_0 = M g cos(theta) / n_wheels`` of the whole vehicle on the
    scenario's gradient (``track.gradient_permille``), shared equally by its wheels."""
    from rackfem.vehicle.builder import GRAVITY_M_PER_S2

    return scenario.vehicle.total_mass_kg * GRAVITY_M_PER_S2 * math.cos(scenario.track.gradient_rad) / n_wheels


# ================================================================================ result
def mount_wheels(pinion_mount: str, pinion_wheelset: int, pinion_bogie: int) -> list[int]:
    """Wheel numbers (1-8, docs/interface.md) carrying the pinion's mount.

    ``"wheelset"``: the two wheels of ``pinion_wheelset`` (``2w - 1``, ``2w``); ``"bogie"``:
    the four wheels of ``pinion_bogie`` (``4b - 3`` .. ``4b``).
    """
    if pinion_mount == "wheelset":
        return [2 * pinion_wheelset - 1, 2 * pinion_wheelset]
    if pinion_mount == "bogie":
        return list(range(4 * pinion_bogie - 3, 4 * pinion_bogie + 1))
    raise ValueError(f"pinion_mount must be 'wheelset' or 'bogie', got {pinion_mount!r}")


def _finite(x: float) -> float | None:
    return float(x) if np.isfinite(x) else None


def rack_safety_indices(result: Any, scenario: Any = None) -> dict[str, Any]:
    """Every rack-specific safety index of one run, as plain numbers for ``summary.json``.

    Parameters
    ----------
    result
        A :class:`rackfem.results.file.Result` (signals of docs/interface.md; the record before
        the attribute ``run_in_s`` is left out).
    scenario
        The run's :class:`rackfem.scenario.parameters.Scenario`; None: read from the result's
        ``scenario_toml`` attribute.

    Returns
    -------
    dict
        ``climb_out`` (safety and margin minima, lift and hold-down extremes, the limit and
        whether it holds), ``engagement`` (depths and limit, or ``available: False`` with the
        reason when the signal :data:`PINION_LIFT_SIGNAL` is not recorded), ``tooth_force``
        (maximum, mean and 99.85 % percentile, the maximum against the rated force), ``y_over_q`` (EN 14363 processing, the limit and
        Nadal's limit), ``dq_over_q``; ``record_length_s`` and ``notes``. A record with fewer than 2
        samples after the run-in gives ``available: False`` with the reason.

    Length: one short block per index around the pure functions above (climb-out, engagement,
    tooth force, Y/Q, dQ/Q), in the order of the returned keys; the blocks share the steady record.
    """
    if scenario is None:
        from rackfem.scenario.loader import scenario_from_toml_text

        scenario = scenario_from_toml_text(str(result.attrs["scenario_toml"]), "result file")
    sp, veh, rack = scenario.safety, scenario.vehicle, scenario.rack
    geometry = StrubGeometry.from_rack_parameters(rack)
    alpha = geometry.pressure_angle_rad
    t = np.asarray(result.time, dtype=float)
    keep = t >= float(result.attrs.get("run_in_s", 0.0)) - 1e-12
    if np.count_nonzero(keep) < 2:
        return {"available": False, "reason": "the record has fewer than 2 samples after the run-in", "record_length_s": 0.0}
    fs = float(result.sample_rate_hz)
    notes: list[str] = []

    def sig(name: str) -> NDArray:
        return np.asarray(result[name], dtype=float)[keep]

    fn = sig("pinion_mesh_force")
    # the mesh's vertical force on the pinion; files without it: sin(alpha) F_n, the model's own value
    fz = sig("pinion_mesh_force_z") if "pinion_mesh_force_z" in result.signals else math.sin(alpha) * fn
    wheels = mount_wheels(veh.pinion_mount, veh.pinion_wheelset, veh.pinion_bogie)
    q_mount = np.column_stack([sig(f"wheel_{k}_normal_force") for k in wheels])
    lift = lift_force_n(fn, alpha, sp.tooth_friction_coefficient, 1.0)
    hold = hold_down_force_n(q_mount, fz, sp.hold_down_device_force_n)
    safety = climb_out_safety(hold, lift)
    margin = climb_out_margin_n(hold, lift)
    s_min = float(np.min(safety))
    out: dict[str, Any] = {
        "climb_out": {
            "definition": "S = F_hold / F_lift; F_lift = F_n (sin(alpha) + mu cos(alpha)) (friction lifting: approach, upper bound); "
                          "F_hold = sum of the mount's wheel normal forces + mesh F_z + hold-down device",
            "safety_min": _finite(s_min),
            "margin_min_n": float(np.min(margin)),
            "lift_force_max_n": float(np.max(lift)),
            "hold_down_force_min_n": float(np.min(hold)),
            "mount_wheels": wheels,
            "tooth_friction_coefficient": sp.tooth_friction_coefficient,
            "hold_down_device_force_n": sp.hold_down_device_force_n,
            "limit": sp.min_climb_out_safety,
            "passed": bool(s_min >= sp.min_climb_out_safety),
        },
    }
    limit_depth = engagement_limit_m(geometry, sp.min_contact_ratio)
    entry = json.loads(result.attrs["rack_entry_json"]) if "rack_entry_json" in result.attrs else None
    engaged = t[keep] >= entry["engagement_time_s"] if entry is not None else np.ones(np.count_nonzero(keep), dtype=bool)
    if entry is not None:  # the rack entry: the pinion is engaged from the engagement on (docs/model.md, "Rack entry")
        util_entry = tooth_force_utilisation(np.array([entry["peak_tooth_force_n"]]), sp.rack_rated_force_n)
        out["rack_entry"] = {"engaged": bool(entry["engaged"]), "engagement_time_s": entry["engagement_time_s"],
                             "peak_tooth_force_n": entry["peak_tooth_force_n"], "peak_tooth_force_utilisation": util_entry,
                             "max_push_down_force_n": entry["max_push_down_force_n"], "max_top_force_n": entry["max_top_force_n"],
                             "max_piece_deflection_m": entry["max_piece_deflection_m"], "passed": bool(entry["engaged"] and util_entry <= 1.0)}
        notes.append("rack entry: the engagement depth from the engagement on")
    if PINION_LIFT_SIGNAL in result.signals and np.any(engaged):
        depth = engagement_depth_m(sig(PINION_LIFT_SIGNAL)[engaged], geometry)
        out["engagement"] = {"available": True, "working_depth_m": working_depth_m(geometry),
                             "depth_min_m": float(np.min(depth)), "depth_max_m": float(np.max(depth)),
                             "limit_m": limit_depth, "min_contact_ratio": sp.min_contact_ratio,
                             "passed": bool(np.min(depth) >= limit_depth)}
    else:
        out["engagement"] = {"available": False, "working_depth_m": working_depth_m(geometry), "limit_m": limit_depth,
                             "min_contact_ratio": sp.min_contact_ratio,
                             "reason": f"signal '{PINION_LIFT_SIGNAL}' (pinion centre distance from the rack above nominal, m) "
                                       "is not recorded" if np.any(engaged) else "the pinion did not engage at the rack entry"}
        notes.append(f"engagement depth needs the signal '{PINION_LIFT_SIGNAL}'")
    util = tooth_force_utilisation(fn, sp.rack_rated_force_n)
    out["tooth_force"] = {"max_n": float(np.max(fn)), "p9985_n": float(np.percentile(fn, EN14363_PERCENTILES[1])),
                          "mean_n": float(np.mean(fn)), "rated_n": sp.rack_rated_force_n, "utilisation": util,
                          "passed": bool(util <= 1.0)}

    q_all = np.column_stack([sig(f"wheel_{k}_normal_force") for k in range(1, 9)])
    gamma = math.radians(scenario.contact.flange_angle_deg)
    nadal = nadal_limit(gamma, sp.nadal_friction_coefficient)
    lateral = [f"wheel_{k}_lateral_force" for k in range(1, 9)]
    speed = np.abs(sig("train_speed")) if "train_speed" in result.signals else None
    moving = speed > MOVING_SPEED_M_PER_S if speed is not None else None
    if all(n in result.signals for n in lateral) and moving is not None and np.count_nonzero(moving) >= 2:
        # Y/Q over the travelled distance (either direction); samples at standstill carry no track length
        y_all = np.column_stack([sig(n) for n in lateral])
        distance = np.concatenate([[0.0], np.cumsum(0.5 * (speed[1:] + speed[:-1]) / fs)])
        yq = y_over_q_en14363(y_all[moving], q_all[moving], distance[moving], fs)
        mx = yq["max_abs_all"]
        out["y_over_q"] = {"max_abs": _finite(mx), "max_abs_per_wheel": [_finite(v) for v in np.atleast_1d(yq["max_abs"])],
                           "p9985_per_wheel": [_finite(v) for v in np.atleast_1d(yq["p9985"])],
                           "p0015_per_wheel": [_finite(v) for v in np.atleast_1d(yq["p0015"])],
                           "windows": int(yq["centres_m"].size), "limit": sp.y_over_q_limit, "nadal_limit": nadal,
                           "flange_angle_deg": scenario.contact.flange_angle_deg,
                           "nadal_friction_coefficient": sp.nadal_friction_coefficient,
                           "passed": None if not np.isfinite(mx) else bool(mx <= min(sp.y_over_q_limit, nadal))}
        if yq["centres_m"].size == 0:
            notes.append(f"Y/Q: the record is shorter than one {EN14363_Y_OVER_Q_WINDOW_M:g} m window")
    else:
        out["y_over_q"] = {"max_abs": None, "limit": sp.y_over_q_limit, "nadal_limit": nadal, "passed": None}
        notes.append(f"Y/Q needs the wheel lateral forces and a moving train (|train_speed| > {MOVING_SPEED_M_PER_S:g} m/s)")
    # dQ/Q about the record mean (the dynamic unloading) and against the static wheel load (with the quasi-static
    # unloading of curves, cant, twist and the gradient's load transfer: what the limit is for)
    dq = dq_over_q(q_all, fs)
    q_static = nominal_static_wheel_load_n(scenario, q_all.shape[1])
    dq_s = dq_over_q(q_all, fs, static_load_n=np.full(q_all.shape[1], q_static))
    out["dq_over_q"] = {"max": dq["max_all"], "max_per_wheel": np.atleast_1d(dq["max"]).tolist(),
                        "max_against_static": dq_s["max_all"],
                        "max_against_static_per_wheel": np.atleast_1d(dq_s["max"]).tolist(),
                        "static_wheel_load_n": q_static, "limit": sp.dq_over_q_limit,
                        "passed": bool(max(dq["max_all"], dq_s["max_all"]) <= sp.dq_over_q_limit)}
    out["record_length_s"] = float(np.count_nonzero(keep)) / fs
    out["notes"] = notes
    return out
