"""Numerical chatter check of the running stage: high-frequency contact forces that the model cannot carry.

The wheel-rail and pinion-rack contacts are coupled to the implicit integrator in a staggered
(explicit) way (:mod:`rackfem.simulation.coupling`): the contact forces are evaluated once at the
start of every step, from the state and a predictor. With flange contact against the contact
stiffness this coupling can go into a bounded oscillation at a high frequency (about 2 kHz at
h = 1e-4 s) that stays finite, so the divergence checks of the run do not see it, but it makes the
wheel forces and every index computed from them (dQ/Q, climb-out safety) wrong.

The indicator: every wheel's normal force recorded at the step rate is high-pass filtered above
:data:`CHATTER_BAND_LOW_HZ` (zero-phase 4th-order Butterworth; the band ends at the step's Nyquist
frequency), and its RMS over windows of :data:`CHATTER_WINDOW_S` (half overlapping) is divided by
the static wheel load Q0 = M g cos(theta) / n_wheels. The band lies three times above the model's
analysis band (up to 500 Hz), so a physical wheel force has little there; the run is flagged when
a window ratio exceeds :data:`CHATTER_THRESHOLD` (docs/model.md, "Numerical chatter check", gives
the measured healthy and unstable levels). The pinion mesh forces are reported the same way but not
checked: the tooth-stiffness variation of the mesh puts a physical force of 0.02-0.11 Q0 into the
band.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass, field

import numpy as np

log = logging.getLogger(__name__)

#: lower edge of the checked band, Hz (three times the 500 Hz analysis band)
CHATTER_BAND_LOW_HZ = 1500.0
#: length of the RMS windows, s (short enough to see the growth where it starts)
CHATTER_WINDOW_S = 0.1
#: flag level of the window RMS in the band over the static wheel load
CHATTER_THRESHOLD = 0.02
#: order of the Butterworth high-pass
_FILTER_ORDER = 4

CHATTER_CAUSE = ("likely cause: the contact coupling (solver.coupling, solver.contact_predictor) is unstable at this "
                 "time step against the contact or flange stiffness; try solver.time_step_s = 5e-5 with the default "
                 "staggered coupling and half-step predictor")


@dataclass
class ChatterCheck:
    """The outcome of :func:`chatter_check`.

    Attributes
    ----------
    available
        False when the step rate leaves no band above :data:`CHATTER_BAND_LOW_HZ` or the record is
        shorter than one window (then ``reason`` says why and nothing is flagged).
    passed
        No window ratio above ``threshold``.
    max_ratio
        The largest window ratio over all checked signals.
    max_signal, max_time_s
        The signal and the window centre (s from the start of the running stage) of ``max_ratio``.
    first_signal, first_time_s
        The signal and window centre of the first window above ``threshold`` (None if passed).
    per_signal
        Signal name -> its largest window ratio (the checked signals).
    monitored
        Signal name -> its largest window ratio (reported, not checked).
    """

    available: bool
    passed: bool = True
    threshold: float = CHATTER_THRESHOLD
    band_low_hz: float = CHATTER_BAND_LOW_HZ
    band_high_hz: float = 0.0
    window_s: float = CHATTER_WINDOW_S
    reference_load_n: float = 0.0
    max_ratio: float = 0.0
    max_signal: str | None = None
    max_time_s: float | None = None
    first_signal: str | None = None
    first_time_s: float | None = None
    per_signal: dict[str, float] = field(default_factory=dict)
    monitored: dict[str, float] = field(default_factory=dict)
    reason: str = ""

    def as_dict(self) -> dict:
        """JSON-ready dict (the result attribute ``numerical_chatter_json``)."""
        return {k: getattr(self, k) for k in self.__dataclass_fields__}


def band_rms_windows(x: np.ndarray, step_rate_hz: float, band_low_hz: float = CHATTER_BAND_LOW_HZ,
                     window_s: float = CHATTER_WINDOW_S) -> tuple[np.ndarray, np.ndarray]:
    """RMS of ``x`` above ``band_low_hz`` over half-overlapping windows of ``window_s``.

    Parameters
    ----------
    x
        Signal sampled at ``step_rate_hz``.
    step_rate_hz
        Sample rate, Hz; ``band_low_hz`` must lie below 0.9 of its Nyquist frequency.
    band_low_hz
        Corner of the zero-phase Butterworth high-pass (order 4, applied forward and backward).
    window_s
        Window length, s.

    Returns
    -------
    centres, rms
        Window centres (s from the first sample) and the band RMS of each window (unit of ``x``);
        empty when ``x`` is shorter than one window.
    """
    from scipy import signal

    x = np.asarray(x, dtype=float)
    n = int(round(window_s * step_rate_hz))
    if n < 2 or len(x) < n:
        return np.zeros(0), np.zeros(0)
    if not band_low_hz < 0.45 * step_rate_hz:
        raise ValueError(f"the band from {band_low_hz:g} Hz needs a step rate above {band_low_hz / 0.45:.0f} Hz, "
                         f"got {step_rate_hz:g} Hz")
    sos = signal.butter(_FILTER_ORDER, band_low_hz, btype="highpass", fs=step_rate_hz, output="sos")
    y = signal.sosfiltfilt(sos, x - x[0])
    hop = max(1, n // 2)
    starts = np.arange(0, len(y) - n + 1, hop)
    c = np.concatenate([[0.0], np.cumsum(y * y)])
    rms = np.sqrt(np.maximum(c[starts + n] - c[starts], 0.0) / n)
    return (starts + 0.5 * n) / step_rate_hz, rms


def chatter_check(signals: dict[str, np.ndarray], step_s: float, reference_load_n: float, t0_s: float = 0.0,
                  threshold: float = CHATTER_THRESHOLD, band_low_hz: float = CHATTER_BAND_LOW_HZ,
                  window_s: float = CHATTER_WINDOW_S, monitored: dict[str, np.ndarray] | None = None) -> ChatterCheck:
    """Check contact forces recorded at the step rate for numerical chatter.

    Parameters
    ----------
    signals
        Name -> force (N) at every step, compared with ``threshold`` (the wheel normal forces).
    monitored
        Name -> force (N) at every step whose ratio is only reported (``monitored`` of the outcome),
        not compared with ``threshold`` (the pinion mesh forces: the tooth-stiffness variation puts a
        physical force into the band, docs/model.md).
    step_s
        Time step h (s); the sample interval of ``signals``.
    reference_load_n
        The force the band RMS is divided by: the static wheel load Q0 (N, > 0).
    t0_s
        Time of the first sample (s), for the reported window times.
    threshold, band_low_hz, window_s
        Flag level of the ratio, band corner (Hz) and window length (s).

    Returns
    -------
    ChatterCheck
    """
    fs = 1.0 / step_s
    out = ChatterCheck(available=True, threshold=threshold, band_low_hz=band_low_hz, band_high_hz=0.5 * fs, window_s=window_s,
                       reference_load_n=float(reference_load_n))
    if not band_low_hz < 0.45 * fs:
        out.available = False
        out.reason = f"the step rate {fs:.0f} Hz leaves no band above {band_low_hz:g} Hz"
        return out
    first = None
    for name, x in signals.items():
        centres, rms = band_rms_windows(x, fs, band_low_hz, window_s)
        if len(rms) == 0:
            out.available = False
            out.reason = f"the record is shorter than one {window_s:g} s window"
            return out
        ratio = rms / reference_load_n
        k = int(np.argmax(ratio))
        out.per_signal[name] = float(ratio[k])
        if out.max_signal is None or ratio[k] > out.max_ratio:
            out.max_ratio, out.max_signal, out.max_time_s = float(ratio[k]), name, float(t0_s + centres[k])
        above = np.flatnonzero(ratio > threshold)
        if len(above) and (first is None or centres[above[0]] < first[1]):
            first = (name, float(centres[above[0]]))
    for name, x in (monitored or {}).items():
        centres, rms = band_rms_windows(x, fs, band_low_hz, window_s)
        out.monitored[name] = float(np.max(rms) / reference_load_n) if len(rms) else 0.0
    if first is not None:
        out.passed = False
        out.first_signal, out.first_time_s = first[0], float(t0_s + first[1])
    return out


def chatter_summary(check: dict | None) -> str:
    """One line for ``rackfem run`` and campaign summaries from the dict of :meth:`ChatterCheck.as_dict`
    (None: a result file written before the check existed)."""
    if check is None:
        return "numerical chatter check: not in this result file"
    if not check.get("available", False):
        return f"numerical chatter check: not done ({check.get('reason', '')})"
    head = (f"wheel normal force RMS above {check['band_low_hz']:g} Hz max {check['max_ratio']:.4f} of the static wheel load "
            f"({check['max_signal']} at {check['max_time_s']:.2f} s), limit {check['threshold']:g}")
    if check["passed"]:
        return f"numerical chatter check: passed, {head}"
    return (f"NUMERICAL CHATTER: {check['first_signal']} above the limit from t = {check['first_time_s']:.2f} s; {head}; "
            f"the wheel forces and safety indices of this run are not valid from there on; {CHATTER_CAUSE}")


def result_chatter(attrs: dict) -> dict | None:
    """The check stored with a result (attribute ``numerical_chatter_json``), None if the file has none."""
    import json

    raw = attrs.get("numerical_chatter_json")
    return None if raw is None else json.loads(str(raw))
