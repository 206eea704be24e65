"""Ride comfort and running safety indices from simulated accelerations and wheel forces.

Frequency weightings (ISO 2631-1, ISO 2631-4, ISO 8041)
-------------------------------------------------------
ISO 2631-1:1997 Annex A (and ISO 8041, ISO 2631-4 Annex A for Wb) defines each weighting as
the product of four analog filters in ``p = j 2 pi f`` (``w_i = 2 pi f_i``)::

    band limiting high pass   H_h = 1 / (1 + sqrt(2) w1 / p + (w1 / p)^2)
    band limiting low pass    H_l = 1 / (1 + sqrt(2) p / w2 + (p / w2)^2)
    a-v transition            H_t = (1 + p / w3) / (1 + p / (Q4 w4) + (p / w4)^2)
    upward step               H_s = (1 + p / (Q5 w5) + (p / w5)^2)
                                    / (1 + p / (Q6 w6) + (p / w6)^2) * (w5 / w6)^2
    W = K H_h H_l H_t H_s

    weighting          f1    f2   f3     f4     Q4    f5    Q5    f6    Q6    K
    Wk (z, 2631-1)     0.4   100  12.5   12.5   0.63  2.37  0.91  3.35  0.91  1
    Wb (z, railway)    0.4   100  16     16     0.55  2.5   0.9   4     0.95  1.024
    Wc (x, seat back)  0.4   100  8      8      0.63  --    --    --    --    1
    Wd (x, y)          0.4   100  2.0    2.0    0.63  --    --    --    --    1

(no upward step where "--"). Wb is the vertical weighting of ISO 2631-4:2001 (railway
passenger comfort) and of EN 12299; its constants are those of ISO 8041 as tabulated in the
Larson Davis HVM200 manual (Table 3.1, "source: ISO 8041") and in two independent open
implementations (HVLab toolbox ``hvweight.m``; ``phonometry`` ``human_vibration.py``). BS 6841
writes the same filter with a unity-gain step and K = 0.4 = 1.024 (2.5 / 4)^2 (tested).

The filters are applied in the frequency domain (FFT of the whole
record, multiplication by ``W(j 2 pi f)``, inverse FFT: exact for periodic records) or as a
digital filter from the bilinear transform (:func:`weighting_sos`, for streaming use). The
frequency-weighted RMS ``a_w`` is the RMS of the weighted signal.

Sperling ride index
-------------------
Sperling & Betzhold (1956), as used by GB/T 5599 and Garg & Dukkipati (1984): per spectral line
of peak amplitude ``A_i`` (cm/s^2) at ``f_i`` (Hz), ``W_i = 0.896 (A_i^3 F(f_i) / f_i)^(1/10)``
and ``W_z = (sum W_i^10)^(1/10)``, over 0.5-30 Hz, with the correction factor::

    vertical   F = 0.325 f^2 (0.5-5.9 Hz), 400 / f^2 (5.9-20 Hz), 1 (> 20 Hz)
    lateral    F = 0.8 f^2  (0.5-5.4 Hz), 650 / f^2 (5.4-26 Hz), 1 (> 26 Hz)

The lines come from one FFT of the whole record (rectangular window); ``A_i = 2 |X_i| / N``.
For broadband signals the sum of ``A_i^3`` depends on the line spacing (a known weakness of
the spectral Sperling sum): compare indices only at equal record lengths.

EN 12299 comfort indices
------------------------
EN 12299:2009, simplified ("standard") method, floor measurement: ``N_MV = 6 sqrt(
(a_XP95)^2 + (a_YP95)^2 + (a_ZP95)^2)``, ``a_P95`` the 95th percentile of the 5 s RMS values
of the weighted floor accelerations, Wd for x and y, **Wb** for z (the standard asks for
5 min of data: 60 blocks). The percentile is taken over however many whole 5 s blocks the
record holds (one block minimum: a short record gives the RMS of the whole record, and the
result says that it is not valid for the record). Continuous comfort ``Cc_x, Cc_y, Cc_z``: the running 5 s RMS of the same weighted
accelerations (reported as their maxima). Scale of ``N_MV`` (EN 12299 / UIC 513, as quoted
in the railway literature; the printed standard was not available here): < 1 very
comfortable, 1-2 comfortable, 2-4 medium, 4-5 uncomfortable, >= 5 very uncomfortable.

Running safety
--------------
Derailment quotient ``Y/Q`` per wheel (lateral over vertical wheel force) and wheel unloading
``dQ/Q = (Q0 - Q) / Q0`` (Q0 static load: given or the record mean). Treatment as in EN
14363:2016 (5.5, 7.5): forces low-pass filtered (4th-order Butterworth, zero phase, 20 Hz),
Y/Q averaged over a 2 m sliding window of track (``n = 2 m / V`` in time), dQ/Q taken from
the filtered signal; their maxima leave out two periods of the low-pass (0.1 s) at each end of
the record, where a zero-phase filter's output depends on the padding, not on the data. Only
the steady record after the run-in is passed in. Limits for information: Y/Q 0.8 (Nadal, EN 14363 for R >= 250 m: the
flange angle and friction define the real limit), dQ/Q 0.6 (GB/T 5599: 0.65).

One-third-octave levels reuse :func:`rackfem.analysis.levels.third_octave_levels`.

Validity of each index for the record
-------------------------------------
:func:`comfort_summary` says for every index whether the record supports it
(``validity``: ``valid``, ``reason``, ``required_s``), against :data:`COMFORT_MIN_RECORD_S`:

* ``en12299_n_mv``: EN 12299 asks for 5 min of data (60 blocks of 5 s) for the mean comfort
  index: 300 s.
* ``en12299_cc``: the continuous comfort needs at least one whole 5 s block.
* ``iso2631``: ISO 2631-1 (clause 5.5) fixes no minimum duration, only one long enough for
  reasonable statistical precision and typical of the exposure. Our rule: ten periods of the
  weightings' lowest corner, the 0.4 Hz band limit: 25 s.
* ``sperling``: the spectral lines must reach down to Sperling's 0.5 Hz: a record of 2 s or
  more (line spacing 1 / T).
* ``y_over_q``: the steady record must hold the 2 m sliding window (2 m / V) beside the
  filter edges (below).
* ``dq_over_q``: longer than the filter edges left out at both ends (2 x 0.1 s).

Values that are not valid keep their number, for information. A weighted acceleration below
:data:`COMFORT_NOISE_FLOOR_M_S2` is round-off, not vibration (on a smooth symmetric track the
lateral car-body acceleration comes out near 1e-15 m/s^2): it is reported as
:data:`BELOW_NOISE_FLOOR` instead of a number, and so is every index computed from that axis
alone (Sperling lateral) and the EN 12299 quantities of that axis. The floor, 1e-9 m/s^2, lies
six orders of magnitude above double-precision round-off of accelerations of order 1 m/s^2 and
seven below the threshold of perception of whole-body vibration (about 0.01 m/s^2 weighted).
"""

from __future__ import annotations

import difflib
import logging
import math
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy import signal as sps

from rackfem.analysis.levels import third_octave_levels

__all__ = [
    "ISO2631_WEIGHTINGS",
    "weighting_response",
    "weighting_sos",
    "weighted_signal",
    "weighted_rms",
    "sperling_correction",
    "sperling_index",
    "en12299_comfort_index",
    "en12299_rating",
    "EN12299_SCALE",
    "derailment_quotient",
    "wheel_unloading",
    "comfort_summary",
    "plot_comfort",
    "SIGNAL_KEYS",
    "COMFORT_MIN_RECORD_S",
    "COMFORT_NOISE_FLOOR_M_S2",
    "BELOW_NOISE_FLOOR",
    "record_validity",
    "steady_part",
]

logger = logging.getLogger(__name__)

#: Shortest record (s) for which each index is valid (module docstring, "Validity").
COMFORT_MIN_RECORD_S: dict[str, float] = {
    "en12299_n_mv": 300.0,   # EN 12299: 5 min, 60 blocks of 5 s
    "en12299_cc": 5.0,       # one 5 s block
    "iso2631": 25.0,         # rackfem rule: 10 periods of the 0.4 Hz band limit (ISO 2631-1 5.5 fixes none)
    "sperling": 2.0,         # lines down to 0.5 Hz
    "dq_over_q": 0.2,        # the two filter-edge periods of the 20 Hz low-pass at each end
}
#: Weighted accelerations below this (m/s^2) are numerical round-off (module docstring).
COMFORT_NOISE_FLOOR_M_S2 = 1e-9
#: What :func:`comfort_summary` reports instead of a value below the noise floor.
BELOW_NOISE_FLOOR = "below noise floor"

#: Weighting constants (module docstring): f1, f2, f3, f4, Q4, f5, Q5, f6, Q6, K (inf: absent).
ISO2631_WEIGHTINGS: dict[str, dict[str, float]] = {
    "Wk": {"f1": 0.4, "f2": 100.0, "f3": 12.5, "f4": 12.5, "Q4": 0.63,
           "f5": 2.37, "Q5": 0.91, "f6": 3.35, "Q6": 0.91, "K": 1.0},
    "Wb": {"f1": 0.4, "f2": 100.0, "f3": 16.0, "f4": 16.0, "Q4": 0.55,
           "f5": 2.5, "Q5": 0.9, "f6": 4.0, "Q6": 0.95, "K": 1.024},
    "Wc": {"f1": 0.4, "f2": 100.0, "f3": 8.0, "f4": 8.0, "Q4": 0.63,
           "f5": math.inf, "Q5": 1.0, "f6": math.inf, "Q6": 1.0, "K": 1.0},
    "Wd": {"f1": 0.4, "f2": 100.0, "f3": 2.0, "f4": 2.0, "Q4": 0.63,
           "f5": math.inf, "Q5": 1.0, "f6": math.inf, "Q6": 1.0, "K": 1.0},
}


def _check_weighting(name: str) -> dict[str, float]:
    if name not in ISO2631_WEIGHTINGS:
        raise ValueError(f"weighting must be one of {sorted(ISO2631_WEIGHTINGS)}, got {name!r}")
    return ISO2631_WEIGHTINGS[name]


def _analog_polys(name: str) -> tuple[NDArray, NDArray]:
    """Numerator and denominator of W(s) as polynomials in s (highest power first)."""
    c = _check_weighting(name)
    w1, w2, w3, w4 = (2.0 * math.pi * c[k] for k in ("f1", "f2", "f3", "f4"))
    r2 = math.sqrt(2.0)
    # H_h = s^2 / (s^2 + sqrt2 w1 s + w1^2);  H_l = w2^2 / (s^2 + sqrt2 w2 s + w2^2)
    num = np.polymul([1.0, 0.0, 0.0], [w2 * w2])
    den = np.polymul([1.0, r2 * w1, w1 * w1], [1.0, r2 * w2, w2 * w2])
    # H_t = (1 + s/w3) / (1 + s/(Q4 w4) + s^2/w4^2) = (w4^2/w3)(s + w3) / (s^2 + w4/Q4 s + w4^2)
    num = np.polymul(num, [w4 * w4 / w3, w4 * w4])
    den = np.polymul(den, [1.0, w4 / c["Q4"], w4 * w4])
    if math.isfinite(c["f5"]):
        w5, w6 = 2.0 * math.pi * c["f5"], 2.0 * math.pi * c["f6"]
        # H_s = (s^2 + w5/Q5 s + w5^2) / (s^2 + w6/Q6 s + w6^2)   [(w6/w5)^2 (w5/w6)^2 = 1]
        num = np.polymul(num, [1.0, w5 / c["Q5"], w5 * w5])
        den = np.polymul(den, [1.0, w6 / c["Q6"], w6 * w6])
    return c["K"] * num, den


def weighting_response(name: str, frequency_hz: ArrayLike) -> NDArray:
    """Complex frequency response ``W(j 2 pi f)`` of a weighting ("Wk", "Wb", "Wc", "Wd")."""
    b, a = _analog_polys(name)
    s = 2j * math.pi * np.asarray(frequency_hz, dtype=float)
    return np.polyval(b, s) / np.polyval(a, s)


def weighting_sos(name: str, fs_hz: float) -> NDArray:
    """Digital second-order sections of a weighting by the bilinear transform.

    Accurate well below the Nyquist frequency (frequency warping ``tan(pi f / fs)``): use
    ``fs >= 1000 Hz`` for the 100 Hz band limit; apply with :func:`scipy.signal.sosfilt`.
    """
    b, a = _analog_polys(name)
    z, p, k = sps.tf2zpk(b, a)
    zd, pd, kd = sps.bilinear_zpk(z, p, k, fs_hz)
    return sps.zpk2sos(zd, pd, kd)


def weighted_signal(x: ArrayLike, fs_hz: float, name: str) -> NDArray:
    """Frequency-weighted signal by FFT filtering of the whole record (mean removed)."""
    a = np.asarray(x, dtype=float)
    n = a.shape[0]
    spec = np.fft.rfft(a - a.mean(axis=0), axis=0)
    h = weighting_response(name, np.fft.rfftfreq(n, 1.0 / fs_hz))
    h = h.reshape((-1,) + (1,) * (a.ndim - 1))
    return np.fft.irfft(spec * h, n=n, axis=0)


def weighted_rms(x: ArrayLike, fs_hz: float, name: str) -> NDArray:
    """Frequency-weighted RMS acceleration ``a_w`` (ISO 2631-1 eq. 1), m/s^2."""
    w = weighted_signal(x, fs_hz, name)
    return np.sqrt(np.mean(w * w, axis=0))


# ================================================================================ Sperling
def sperling_correction(frequency_hz: ArrayLike, direction: str = "vertical") -> NDArray:
    """Sperling's frequency correction factor F(f) (module docstring)."""
    f = np.asarray(frequency_hz, dtype=float)
    if direction == "vertical":
        f1, c1, f2, c2 = 5.9, 0.325, 20.0, 400.0
    elif direction == "lateral":
        f1, c1, f2, c2 = 5.4, 0.8, 26.0, 650.0
    else:
        raise ValueError(f"direction must be 'vertical' or 'lateral', got {direction!r}")
    with np.errstate(divide="ignore"):
        return np.where(f < f1, c1 * f * f, np.where(f < f2, c2 / (f * f), 1.0))


def sperling_index(
    acceleration_m_s2: ArrayLike, fs_hz: float, direction: str = "vertical",
    band_hz: tuple[float, float] = (0.5, 30.0),
) -> float:
    """Sperling ride index W_z of an acceleration record (module docstring).

    Parameters
    ----------
    acceleration_m_s2
        Acceleration record, m/s^2 (1-D).
    fs_hz
        Sampling frequency, Hz.
    direction
        ``"vertical"`` or ``"lateral"`` (selects F(f)).
    band_hz
        Lines included (0.5-30 Hz, Sperling's range).
    """
    a = np.asarray(acceleration_m_s2, dtype=float)
    n = a.size
    amp_cm = 2.0 * np.abs(np.fft.rfft(a - a.mean())) / n * 100.0
    f = np.fft.rfftfreq(n, 1.0 / fs_hz)
    m = (f >= band_hz[0]) & (f <= band_hz[1])
    if n % 2 == 0:
        m[-1] = False  # the Nyquist line has no factor 2
    terms = 0.896**10 * amp_cm[m] ** 3 * sperling_correction(f[m], direction) / f[m]
    return float(np.sum(terms) ** 0.1)


# ================================================================================ EN 12299
#: EN 12299 N_MV comfort scale: (upper bound, label); module docstring.
EN12299_SCALE: tuple[tuple[float, str], ...] = (
    (1.0, "very comfortable"), (2.0, "comfortable"), (4.0, "medium"),
    (5.0, "uncomfortable"), (math.inf, "very uncomfortable"),
)


def en12299_rating(n_mv: float) -> str:
    """Verbal EN 12299 rating of a mean comfort index N_MV (:data:`EN12299_SCALE`)."""
    for upper, label in EN12299_SCALE:
        if n_mv < upper:
            return label
    return EN12299_SCALE[-1][1]


def en12299_comfort_index(
    acc_x_m_s2: ArrayLike | None, acc_y_m_s2: ArrayLike | None, acc_z_m_s2: ArrayLike | None,
    fs_hz: float, block_s: float = 5.0, percentile: float = 95.0,
) -> dict[str, Any]:
    """EN 12299 mean comfort N_MV (simplified method) and continuous comfort Cc.

    Parameters
    ----------
    acc_x_m_s2, acc_y_m_s2, acc_z_m_s2
        Car-body floor accelerations, m/s^2 (None: axis absent, counts as zero).
    fs_hz
        Sampling frequency, Hz.
    block_s
        RMS block length (5 s).
    percentile
        Percentile of the block RMS values (95).

    Returns
    -------
    dict
        ``n_mv``, ``rating``, the percentiles ``a_xp95_m_s2``, ``a_yp95_m_s2``, ``a_zp95_m_s2``
        (Wd, Wd, Wb), the maxima of the 5 s running RMS ``cc_x_max_m_s2`` ... (only for the
        axes given), and ``n_blocks``.
    """
    out: dict[str, Any] = {}
    total = 0.0
    n_blocks = 0
    n_block = int(round(block_s * fs_hz))
    for key, x, wname in (("x", acc_x_m_s2, "Wd"), ("y", acc_y_m_s2, "Wd"),
                          ("z", acc_z_m_s2, "Wb")):
        if x is None:
            out[f"a_{key}p95_m_s2"] = 0.0
            continue
        w = weighted_signal(x, fs_hz, wname)
        nb = int(len(w) // n_block)
        if nb >= 1:
            blocks = w[: nb * n_block].reshape(nb, -1)
            rms_blocks = np.sqrt(np.mean(blocks * blocks, axis=1))
            c = np.concatenate(([0.0], np.cumsum(w * w)))
            running = np.sqrt(np.maximum(c[n_block:] - c[:-n_block], 0.0) / n_block)
        else:  # shorter than one block: the RMS of the whole record (see the validity entries)
            logger.debug("EN 12299: record shorter than one %.0f s block; using its RMS", block_s)
            rms_blocks = np.array([np.sqrt(np.mean(w * w))])
            running = rms_blocks
        n_blocks = max(n_blocks, rms_blocks.size)
        p95 = float(np.percentile(rms_blocks, percentile))
        out[f"a_{key}p95_m_s2"] = p95
        out[f"cc_{key}_max_m_s2"] = float(np.max(running))
        total += p95 * p95
    out["n_mv"] = 6.0 * math.sqrt(total)
    out["rating"] = en12299_rating(out["n_mv"])
    out["n_blocks"] = float(n_blocks)
    return out


# ================================================================================ safety
def _lowpass(x: NDArray, fs_hz: float, cutoff_hz: float | None) -> NDArray:
    if cutoff_hz is None or cutoff_hz >= 0.5 * fs_hz:
        return x
    sos = sps.butter(4, cutoff_hz, fs=fs_hz, output="sos")
    if x.shape[0] <= 3 * 2 * sos.shape[0]:
        return x
    # pad (odd extension) by three periods of the cut-off, the filter's settling time: scipy's
    # default of a dozen samples leaves an edge transient that the wheel-unloading maximum picked
    # up at the start of the record (1.2 % of Q on a 20 Hz filter at 5 kHz)
    padlen = min(x.shape[0] - 1, int(math.ceil(3.0 * fs_hz / cutoff_hz)))
    return sps.sosfiltfilt(sos, x, axis=0, padlen=padlen)


def _sliding_mean(x: NDArray, n: int) -> NDArray:
    if n <= 1:
        return x
    kernel = np.ones(n) / n
    pad = n // 2
    xp = np.pad(x, [(pad, n - 1 - pad)] + [(0, 0)] * (x.ndim - 1), mode="edge")
    return np.apply_along_axis(lambda v: np.convolve(v, kernel, mode="valid"), 0, xp)


def derailment_quotient(
    lateral_force_n: ArrayLike, vertical_force_n: ArrayLike, fs_hz: float,
    speed_m_s: float | None, window_m: float = 2.0, lowpass_hz: float | None = 20.0,
    min_vertical_force_n: float = 1.0,
) -> dict[str, Any]:
    """Derailment quotient Y/Q per wheel with the EN 14363 treatment (module docstring).

    Parameters
    ----------
    lateral_force_n, vertical_force_n
        Wheel forces Y and Q, shape (n_samples,) or (n_samples, n_wheels), N (Q > 0).
    fs_hz
        Sampling frequency, Hz.
    speed_m_s
        Vehicle speed for the 2 m window (None or <= 0: no sliding mean).
    window_m
        Sliding-window length of track, m.
    lowpass_hz
        Force low-pass cut-off, Hz (None: none).
    min_vertical_force_n
        Q floor against division by zero (a lifted wheel).

    Returns
    -------
    dict
        ``y_over_q`` (processed history), ``max_abs`` per wheel, ``max_abs_all`` (the maxima
        leave out two periods of the low-pass at each end of the record: filter edges).
    """
    y = _lowpass(np.asarray(lateral_force_n, dtype=float), fs_hz, lowpass_hz)
    q = _lowpass(np.asarray(vertical_force_n, dtype=float), fs_hz, lowpass_hz)
    ratio = y / np.maximum(q, min_vertical_force_n)
    if speed_m_s is not None and speed_m_s > 0.0:
        ratio = _sliding_mean(ratio, int(round(window_m / speed_m_s * fs_hz)))
    mx = np.max(np.abs(filter_interior(ratio, fs_hz, lowpass_hz)), axis=0)
    return {"y_over_q": ratio, "max_abs": mx, "max_abs_all": float(np.max(mx))}


def filter_interior(x: NDArray, fs_hz: float, lowpass_hz: float | None) -> NDArray:
    """``x`` without two periods of the low-pass cut-off at each end, where the zero-phase filter's
    output depends on how the record is padded rather than on the data (the maxima are taken
    here; the histories keep every sample). The slowest pole pair of the 4th-order Butterworth
    has damping ratio cos(67.5 deg) = 0.383, so an edge transient decays as
    exp(-0.383 * 2 pi f_c t): to 0.8 % after two periods 2 / f_c. Unchanged without a low-pass
    or for a record shorter than eight such periods."""
    if lowpass_hz is None or lowpass_hz >= 0.5 * fs_hz:
        return x
    edge = int(math.ceil(2.0 * fs_hz / lowpass_hz))
    return x[edge:-edge] if x.shape[0] > 4 * edge else x


def wheel_unloading(
    vertical_force_n: ArrayLike, fs_hz: float, static_load_n: ArrayLike | None = None,
    lowpass_hz: float | None = 20.0,
) -> dict[str, Any]:
    """Wheel unloading ``dQ/Q = (Q0 - Q) / Q0`` per wheel (positive: unloaded).

    The maxima leave out two periods of the low-pass at each end of the record (filter edges).

    Returns
    -------
    dict
        ``dq_over_q`` history, ``max`` per wheel, ``max_all``.
    """
    q = np.asarray(vertical_force_n, dtype=float)
    q0 = np.mean(q, axis=0) if static_load_n is None else np.asarray(static_load_n, dtype=float)
    dq = (q0 - _lowpass(q, fs_hz, lowpass_hz)) / q0
    mx = np.max(filter_interior(dq, fs_hz, lowpass_hz), axis=0)
    return {"dq_over_q": dq, "max": mx, "max_all": float(np.max(mx))}


# ================================================================================ summary
#: Keys accepted by :func:`comfort_summary`.
SIGNAL_KEYS = (
    "acc_x_m_s2", "acc_y_m_s2", "acc_z_m_s2", "wheel_lateral_force_n",
    "wheel_vertical_force_n", "speed_m_s", "static_wheel_load_n",
)


def _check_keys(signals: dict) -> None:
    for k in signals:
        if k not in SIGNAL_KEYS:
            hint = difflib.get_close_matches(k, SIGNAL_KEYS, n=1)
            raise ValueError(f"unknown signal {k!r}" + (f"; did you mean {hint[0]!r}?" if hint
                             else f"; expected one of {SIGNAL_KEYS}"))


def steady_part(signals: dict[str, Any], fs: float, skip_s: float) -> dict[str, Any]:
    """``signals`` without their first ``skip_s`` seconds (the run-in); scalars unchanged."""
    n = int(round(max(0.0, float(skip_s)) * fs))
    if n == 0:
        return dict(signals)
    out = {}
    for k, v in signals.items():
        a = np.asarray(v) if v is not None else None
        out[k] = a[n:] if (a is not None and a.ndim >= 1 and k not in ("speed_m_s", "static_wheel_load_n")) else v
    return out


def comfort_summary(signals: dict[str, Any], fs: float, skip_s: float = 0.0) -> dict[str, Any]:
    """Comfort and safety indices for ``summary.json`` (plain floats and lists).

    Long by its parameter documentation and the one dictionary it fills, index by index.

    Parameters
    ----------
    signals
        Any of :data:`SIGNAL_KEYS`: car-body floor accelerations ``acc_x_m_s2``,
        ``acc_y_m_s2``, ``acc_z_m_s2`` (1-D, m/s^2); wheel forces ``wheel_lateral_force_n``,
        ``wheel_vertical_force_n`` ((n_samples, n_wheels), N); ``speed_m_s`` (float, for the
        2 m Y/Q window); ``static_wheel_load_n`` (scalar or per wheel). Unknown keys raise.
    fs
        Sampling frequency, Hz.
    skip_s
        Leading seconds left out (pass the run-in, ``run_in_s``, when the signals start with
        it): every index, Y/Q and dQ/Q included, is computed on the steady part only.

    Returns
    -------
    dict
        ``iso2631`` (a_w per axis with Wd, Wd, Wk and their vector sum, k = 1; plus the
        vertical a_w with the railway weighting Wb), ``sperling`` (vertical / lateral),
        ``en12299`` (N_MV, its rating, percentiles, continuous comfort maxima), ``safety`` (Y/Q and dQ/Q maxima),
        ``third_octave_z`` (nominal mid frequencies, levels dB re 1e-6 m/s^2);
        ``record_length_s``, ``validity`` per index, ``below_noise_floor`` and
        ``noise_floor_m_s2`` (module docstring, "Validity").
    """
    _check_keys(signals)
    signals = steady_part(signals, fs, skip_s)
    out: dict[str, Any] = {"fs_hz": float(fs)}
    acc = {ax: signals.get(f"acc_{ax}_m_s2") for ax in "xyz"}
    iso: dict[str, float] = {}
    for ax, wname in (("x", "Wd"), ("y", "Wd"), ("z", "Wk")):
        if acc[ax] is not None:
            iso[f"a_w{ax}_m_s2"] = float(weighted_rms(acc[ax], fs, wname))
    if iso:
        iso["a_v_m_s2"] = float(math.sqrt(sum(v * v for v in iso.values())))
        if acc["z"] is not None:  # ISO 2631-4 railway vertical weighting, for comparison
            iso["a_wz_wb_m_s2"] = float(weighted_rms(acc["z"], fs, "Wb"))
        out["iso2631"] = iso
    sperl: dict[str, float] = {}
    if acc["z"] is not None:
        sperl["vertical"] = sperling_index(acc["z"], fs, "vertical")
    if acc["y"] is not None:
        sperl["lateral"] = sperling_index(acc["y"], fs, "lateral")
    if sperl:
        out["sperling"] = sperl
    if any(a is not None for a in acc.values()):
        out["en12299"] = en12299_comfort_index(acc["x"], acc["y"], acc["z"], fs)
    if acc["z"] is not None:
        z = np.asarray(acc["z"], dtype=float)
        n = z.size
        spec = np.fft.rfft(z - z.mean()) / n
        line = np.abs(spec) * math.sqrt(2.0)
        line[0] = 0.0
        if n % 2 == 0:
            line[-1] /= math.sqrt(2.0)
        # bands from 1 Hz, but none below two line spacings of the record (no band of one line)
        bands, levels, _ = third_octave_levels(np.fft.rfftfreq(n, 1.0 / fs), line, kind="rms",
                                               f_min=max(1.0, 2.0 * fs / n), f_max=min(500.0, 0.4 * fs))
        out["third_octave_z"] = {"nominal_hz": bands.nominal.tolist(),
                                 "level_db": np.round(levels, 3).tolist()}
    safety: dict[str, Any] = {}
    qf = signals.get("wheel_vertical_force_n")
    yf = signals.get("wheel_lateral_force_n")
    if qf is not None and yf is not None:
        yq = derailment_quotient(yf, qf, fs, signals.get("speed_m_s"))
        safety["y_over_q_max"] = float(yq["max_abs_all"])
        safety["y_over_q_max_per_wheel"] = np.atleast_1d(yq["max_abs"]).tolist()
    if qf is not None:
        dq = wheel_unloading(qf, fs, signals.get("static_wheel_load_n"))
        safety["dq_over_q_max"] = float(dq["max_all"])
        safety["dq_over_q_max_per_wheel"] = np.atleast_1d(dq["max"]).tolist()
    if safety:
        out["safety"] = safety
    n = _record_samples(signals)
    out["record_length_s"] = n / float(fs)
    speed = signals.get("speed_m_s")
    out["validity"] = record_validity(n / float(fs), speed, [k for k in ("iso2631", "sperling", "en12299", "safety")
                                                            if k in out], tolerance_s=2.0 / float(fs))
    out["noise_floor_m_s2"] = COMFORT_NOISE_FLOOR_M_S2
    out["below_noise_floor"] = _mark_noise_floor(out, acc, fs)
    return out


def _record_samples(signals: dict[str, Any]) -> int:
    for key in ("acc_z_m_s2", "acc_y_m_s2", "acc_x_m_s2", "wheel_vertical_force_n", "wheel_lateral_force_n"):
        if signals.get(key) is not None:
            return int(np.asarray(signals[key]).shape[0])
    return 0


def record_validity(record_s: float, speed_m_s: float | None = None,
                    groups: list[str] | tuple[str, ...] = ("iso2631", "sperling", "en12299", "safety"),
                    y_q_window_m: float = 2.0, tolerance_s: float = 0.0) -> dict[str, dict[str, Any]]:
    """Whether a record of ``record_s`` seconds supports each comfort and safety index.

    Parameters
    ----------
    record_s
        Length of the analysed (steady) record, s.
    speed_m_s
        Train speed (for the Y/Q window); None: the Y/Q window is not checked.
    groups
        Index groups present: ``iso2631``, ``sperling``, ``en12299``, ``safety``.
    y_q_window_m
        Y/Q sliding window, m.
    tolerance_s
        Slack on the required length (a sample or two of a sampled record).

    Returns
    -------
    dict
        Per index (``iso2631``, ``sperling``, ``en12299_n_mv``, ``en12299_cc``, ``y_over_q``,
        ``dq_over_q``): ``valid`` (bool), ``required_s``, ``reason``.
    """
    need = dict(COMFORT_MIN_RECORD_S)
    why = {
        "en12299_n_mv": "EN 12299 mean comfort needs 5 min of data (60 blocks of 5 s)",
        "en12299_cc": "EN 12299 continuous comfort needs one whole 5 s block",
        "iso2631": "ISO 2631-1 fixes no minimum; rackfem asks for 10 periods of the 0.4 Hz band limit",
        "sperling": "Sperling's lines must reach down to 0.5 Hz (line spacing 1 / record length)",
        "dq_over_q": "the maxima leave out two periods of the 20 Hz force low-pass at each end",
    }
    names = {"iso2631": ["iso2631"], "sperling": ["sperling"], "en12299": ["en12299_n_mv", "en12299_cc"],
             "safety": ["y_over_q", "dq_over_q"]}
    if speed_m_s is not None and speed_m_s > 0:
        need["y_over_q"] = y_q_window_m / float(speed_m_s) + COMFORT_MIN_RECORD_S["dq_over_q"]
        why["y_over_q"] = (f"the record must hold the {y_q_window_m:g} m Y/Q window ({y_q_window_m:g} m / V) "
                           f"beside the filter edges left out at both ends")
    else:
        need["y_over_q"] = COMFORT_MIN_RECORD_S["dq_over_q"]
        why["y_over_q"] = "no speed given (no sliding window): longer than the filter edges left out at both ends"
    out: dict[str, dict[str, Any]] = {}
    for g in groups:
        for name in names.get(g, []):
            ok = record_s + tolerance_s + 1e-9 >= need[name]
            out[name] = {"valid": bool(ok), "required_s": float(need[name]),
                         "reason": ("record long enough" if ok else f"{record_s:.3g} s record: {why[name]}")}
    return out


def _mark_noise_floor(out: dict[str, Any], acc: dict[str, Any], fs: float) -> list[str]:
    """Replace the values below the noise floor by :data:`BELOW_NOISE_FLOOR`; return their names."""
    floor = COMFORT_NOISE_FLOOR_M_S2
    quiet_axes = set()
    for ax, wname in (("x", "Wd"), ("y", "Wd"), ("z", "Wk")):
        if acc[ax] is not None and float(weighted_rms(acc[ax], fs, wname)) < floor:
            quiet_axes.add(ax)
    marked: list[str] = []

    def mark(section: str, key: str) -> None:
        if isinstance(out.get(section), dict) and isinstance(out[section].get(key), float):
            out[section][key] = BELOW_NOISE_FLOOR
            marked.append(f"{section}.{key}")

    iso = out.get("iso2631", {})
    for key in [k for k, v in iso.items() if isinstance(v, float) and v < floor]:
        mark("iso2631", key)
    if "y" in quiet_axes:
        mark("sperling", "lateral")
    if "z" in quiet_axes:
        mark("sperling", "vertical")
    for ax in sorted(quiet_axes):
        mark("en12299", f"a_{ax}p95_m_s2")
        mark("en12299", f"cc_{ax}_max_m_s2")
    if quiet_axes >= {ax for ax in "xyz" if acc[ax] is not None}:
        mark("en12299", "n_mv")
        if "en12299.n_mv" in marked:
            out["en12299"]["rating"] = BELOW_NOISE_FLOOR
    return marked


def _identical_columns(x: NDArray, rtol: float = 1e-3) -> list[list[int]]:
    """Groups of columns of ``x`` that agree to ``rtol`` of the plotted range (they would draw as one line)."""
    scale = max(float(np.max(x) - np.min(x)), 1e-12 * max(float(np.max(np.abs(x))), 1e-300))
    groups: list[list[int]] = []
    for j in range(x.shape[1]):
        for g in groups:
            if float(np.max(np.abs(x[:, j] - x[:, g[0]]))) <= rtol * scale:
                g.append(j)
                break
        else:
            groups.append([j])
    return groups


def _fmt_value(v: Any, unit: str = "") -> str:
    if isinstance(v, str):
        return v
    return f"{v:.3g}{(' ' + unit) if unit else ''}"


def _invalid_note(summary: dict[str, Any]) -> str:
    bad = [f"{k} (needs {v['required_s']:.3g} s)" for k, v in summary.get("validity", {}).items() if not v["valid"]]
    if not bad:
        return ""
    return f"not valid for this {summary['record_length_s']:.3g} s record: " + ", ".join(bad)


def plot_comfort(signals: dict[str, Any], fs: float, path: str | Path,
                 title: str = "", t0_s: float = 0.0, skip_s: float = 0.0) -> Path:
    """One PNG per run: weighted accelerations, one-third-octave levels, Y/Q and dQ/Q.

    Long because it draws one figure of four panels in one pass (each panel a few calls on shared
    axes and data); split per panel, each piece would need the whole set of signals again.

    Only the steady record is drawn: pass it alone, or the whole record with ``skip_s`` = the
    run-in. ``t0_s`` is the time of the first sample passed (for the time axis). The title gives
    a_v, Sperling and N_MV with three significant figures, values below the noise floor as such,
    and a footer names the indices the record is too short for. matplotlib (Agg) is imported
    here only. Returns the written path.
    """
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    _check_keys(signals)
    signals = steady_part(signals, fs, skip_s)
    t0_s = t0_s + (int(round(max(0.0, skip_s) * fs)) / fs if skip_s else 0.0)
    summary = comfort_summary(signals, fs)
    fig = Figure(figsize=(12, 8), layout="constrained")
    FigureCanvasAgg(fig)
    axes = fig.subplots(2, 2)
    time_label = "time from start of running stage, s" if t0_s else "time in the analysed record, s"
    ax = axes[0, 0]
    for axis, wname in (("x", "Wd"), ("y", "Wd"), ("z", "Wk")):
        a = signals.get(f"acc_{axis}_m_s2")
        if a is None:
            continue
        w = weighted_signal(a, fs, wname)
        a_w = float(np.sqrt(np.mean(w * w)))
        if a_w < COMFORT_NOISE_FLOOR_M_S2:
            ax.plot([], [], " ", label=f"{axis} ({wname}): {BELOW_NOISE_FLOOR}")
            continue
        ax.plot(t0_s + np.arange(w.size) / fs, w, lw=0.7, label=f"{axis} ({wname}), a_w = {a_w:.3g} m/s$^2$")
    ax.set_xlabel(time_label)
    ax.set_ylabel("weighted acceleration, m/s$^2$")
    ax.set_title("Car-body floor acceleration, frequency-weighted (ISO 2631-1)", fontsize=10)
    ax.legend(fontsize=8, loc="upper right")
    ax.grid(alpha=0.3)
    ax = axes[0, 1]
    if "third_octave_z" in summary:
        t3 = summary["third_octave_z"]
        ax.bar(range(len(t3["nominal_hz"])), t3["level_db"], color="tab:blue")
        ax.set_xticks(range(len(t3["nominal_hz"])))
        ax.set_xticklabels([f"{f:g}" for f in t3["nominal_hz"]], rotation=90, fontsize=7)
        ax.set_ylabel("L$_a$, dB re 1e-6 m/s$^2$")
        ax.set_xlabel("one-third-octave band (nominal mid frequency), Hz")
        ax.set_title("Car-body vertical acceleration, one-third-octave levels (unweighted)", fontsize=10)
        ax.grid(alpha=0.3, axis="y")
    qf, yf = signals.get("wheel_vertical_force_n"), signals.get("wheel_lateral_force_n")
    wheel_names = None
    if qf is not None:
        nw = np.atleast_2d(np.asarray(qf).T).shape[0]
        wheel_names = [f"wheel {k} ({'left' if k % 2 else 'right'}, wheelset {(k + 1) // 2})" for k in range(1, nw + 1)]
    for ax, key, label, limit in ((axes[1, 0], "y_over_q", "Y/Q (20 Hz low-pass, 2 m mean)", 0.8),
                                  (axes[1, 1], "dq_over_q", "dQ/Q (20 Hz low-pass)", 0.6)):
        if qf is None or (key == "y_over_q" and yf is None):
            ax.set_visible(False)
            continue
        if key == "y_over_q":
            hist = derailment_quotient(yf, qf, fs, signals.get("speed_m_s"))["y_over_q"]
        else:
            hist = wheel_unloading(qf, fs, signals.get("static_wheel_load_n"))["dq_over_q"]
        hist = np.asarray(hist).reshape(len(hist), -1)
        t = t0_s + np.arange(hist.shape[0]) / fs
        # the filter edges (two low-pass periods at each end) are not evaluated: not drawn either
        edge = (hist.shape[0] - filter_interior(hist, fs, 20.0).shape[0]) // 2
        if edge:
            hist, t = hist[edge:-edge], t[edge:-edge]
        for group in _identical_columns(hist):
            j = group[0]
            if len(group) == 1:
                line = wheel_names[j] if wheel_names else f"wheel {j + 1}"
            else:
                line = f"wheels {', '.join(str(g + 1) for g in group)} (curves coincide)"
            ax.plot(t, hist[:, j], lw=0.8, label=line)
        ax.set_ylabel(label)
        ax.set_xlabel(time_label)
        peak = summary["safety"][f"{key}_max"]
        ax.set_title(f"{label.split(' ')[0]} per wheel: maximum {_fmt_value(peak)} (limit for information {limit:g})",
                     fontsize=10)
        ax.legend(fontsize=7, ncol=2, loc="best")
        ax.grid(alpha=0.3)
    text = []
    if "iso2631" in summary:
        text.append(f"a_v = {_fmt_value(summary['iso2631']['a_v_m_s2'], 'm/s²')}")
    if "sperling" in summary:
        text.append("Sperling " + ", ".join(f"{k} {_fmt_value(v)}" for k, v in summary["sperling"].items()))
    if "en12299" in summary:
        text.append(f"N_MV = {_fmt_value(summary['en12299']['n_mv'])}")
    fig.suptitle((title + ":  " if title else "") + ";  ".join(text), fontsize=11)
    note = _invalid_note(summary)
    if note:
        fig.supxlabel(note, fontsize=8, color="tab:red")
    path = Path(path)
    fig.savefig(path, dpi=120)
    logger.info("comfort plot written to %s", path)
    return path
