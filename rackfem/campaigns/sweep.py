"""Parameter sweeps: the cartesian product of the ``[sweep]`` axes of a scenario, run as a campaign.

A scenario declares its sweep in the ``[sweep]`` section (comma-separated values per axis, an
empty axis is not swept)::

    [sweep]
    speeds_kmh = "15, 20, 30"
    gradient_permille = "60, 120"
    carbody_mass_kg = "32000, 40000"   # car-body load
    mesh_level = ""                    # flex.mesh_level, e.g. "coarse, medium"
    rack_pitch_error_std_m = ""        # irregularity.rack_pitch_error_std_m, e.g. "0, 2e-4"

:func:`expand_sweep` turns it into one :class:`~rackfem.campaigns.executor.RunSpec` per combination; each
carries the fully resolved scenario with the override applied (and the ``[sweep]`` section reset,
since it does not change a run), so each run has its own content hash and a sweep extended by a
value reuses every run it already finished. :func:`run_sweep` runs them with
:func:`~rackfem.campaigns.executor.run_campaign` and writes a table of :func:`key_scalars` per run.
"""

from __future__ import annotations

import csv
import dataclasses
import io
import itertools
import json
import logging
import math
from pathlib import Path

import numpy as np

from rackfem._io import atomic_write_text
from rackfem.campaigns.executor import RunOutcome, RunSpec, run_campaign
from rackfem.results.file import Result
from rackfem.scenario import Scenario, apply_overrides, scenario_to_toml
from rackfem.scenario.parameters import SweepParameters

log = logging.getLogger(__name__)

#: sweep axis -> the (section, parameter) it sets
SWEEP_TARGETS: dict[str, tuple[str, str]] = {
    "gradient_permille": ("track", "gradient_permille"),
    "carbody_mass_kg": ("vehicle", "carbody_mass_kg"),
    "mesh_level": ("flex", "mesh_level"),
    "rack_pitch_error_std_m": ("irregularity", "rack_pitch_error_std_m"),
}

#: key scalars of a run, name -> unit (the columns of the sweep table and the regression quantities)
SCALAR_UNITS: dict[str, str] = {
    "wheel_load_mean_n": "N",
    "wheel_load_rms_dynamic_n": "N",
    "mesh_force_mean_n": "N",
    "mesh_force_rms_dynamic_n": "N",
    "mesh_force_peak_frequency_hz": "Hz",
    "carbody_acc_z_level_db": "dB re 1e-6 m/s^2",
}


@dataclasses.dataclass(frozen=True)
class SweepPoint:
    """One combination of a sweep.

    Attributes
    ----------
    speed_kmh
        Running speed.
    overrides
        Dotted parameter -> value set by the sweep (only the swept axes), e.g.
        ``{"track.gradient_permille": 60.0}``.
    spec
        The run: resolved scenario text with the overrides applied, speed, duration.
    """

    speed_kmh: float
    overrides: dict
    spec: RunSpec


def sweep_points(scenario: Scenario, duration_s: float | None = None) -> list[SweepPoint]:
    """Expand the ``[sweep]`` section into its combinations (cartesian product, speed fastest).

    Parameters
    ----------
    scenario
        Resolved scenario with a ``sweep`` section.
    duration_s
        Recorded seconds per run; default ``study.duration_s``.

    Returns
    -------
    list of SweepPoint
        In the order: first axis slowest (gradient, car-body mass, mesh level, rack pitch error), speed fastest.

    Raises
    ------
    ScenarioError
        A swept value outside the range of the parameter it sets; the message names the key.
    """
    sw = scenario.sweep
    duration = scenario.study.duration_s if duration_s is None else float(duration_s)
    axes = {name: sw.axis(name) for name in SWEEP_TARGETS if sw.axis(name)}
    if "mesh_level" in axes and scenario.flex.wheelsets == "rigid" and scenario.flex.pinion == "rigid":
        log.warning("sweep.mesh_level is swept but every body is rigid (flex.wheelsets, flex.pinion): the runs will be identical")
    base = dataclasses.replace(scenario, sweep=SweepParameters())
    points = []
    names = list(axes)
    for combo in itertools.product(*(axes[n] for n in names)):
        nested: dict[str, dict] = {}
        dotted = {}
        for name, value in zip(names, combo):
            section, key = SWEEP_TARGETS[name]
            nested.setdefault(section, {})[key] = value
            dotted[f"{section}.{key}"] = value
        resolved = apply_overrides(base, nested, "override") if nested else base
        text = scenario_to_toml(resolved, with_sources=False)
        for speed in sw.axis("speeds_kmh"):
            points.append(SweepPoint(speed, dotted, RunSpec(text, speed, duration, "sweep")))
    return points


def expand_sweep(scenario: Scenario, duration_s: float | None = None) -> list[RunSpec]:
    """The runs of the scenario's sweep, one :class:`RunSpec` per combination (see :func:`sweep_points`)."""
    return [p.spec for p in sweep_points(scenario, duration_s)]


def peak_frequency(x: np.ndarray, fs: float, band_hz: tuple[float, float] = (1.0, 500.0), pad: int = 8) -> float:
    """Frequency of the largest spectral peak of ``x`` (mean removed, Hann window).

    The spectrum is zero-padded ``pad`` times, so the peak is interpolated finer than the
    ``1 / T`` line spacing of a short record; the result is deterministic.

    Parameters
    ----------
    x
        Samples.
    fs
        Sampling rate, Hz.
    band_hz
        Frequencies searched.
    pad
        Zero-padding factor.
    """
    x = np.asarray(x, dtype=float)
    if x.size < 4:
        return math.nan
    n = pad * x.size
    spec = np.abs(np.fft.rfft((x - x.mean()) * np.hanning(x.size), n=n))
    f = np.fft.rfftfreq(n, 1.0 / fs)
    sel = (f >= band_hz[0]) & (f <= band_hz[1])
    if not np.any(sel):
        return math.nan
    return float(f[sel][np.argmax(spec[sel])])


def key_scalars(result: Result) -> dict[str, float]:
    """Key scalars of one run, over the recorded time after ``run_in_s``.

    Returns
    -------
    dict
        ``wheel_load_mean_n``: mean normal force over the 8 wheels and time;
        ``wheel_load_rms_dynamic_n``: RMS of the wheel-load fluctuation about each wheel's mean,
        pooled over the 8 wheels; ``mesh_force_mean_n`` and ``mesh_force_rms_dynamic_n``: mean
        and RMS fluctuation (standard deviation) of the pinion-rack normal tooth force;
        ``mesh_force_peak_frequency_hz``: largest peak of its spectrum (1-500 Hz);
        ``carbody_acc_z_level_db``: car-body vertical acceleration level
        ``20 lg(a_rms / 1e-6 m/s^2)`` (paper Eq. 8). Units in :data:`SCALAR_UNITS`.
    """
    from rackfem.analysis.levels import signal_level

    steady = result.steady()
    wheels = np.column_stack([np.asarray(steady[f"wheel_{k}_normal_force"], dtype=float) for k in range(1, 9)])
    mesh = np.asarray(steady["pinion_mesh_force"], dtype=float)
    fs = result.sample_rate_hz
    return {
        "wheel_load_mean_n": float(wheels.mean()),
        "wheel_load_rms_dynamic_n": float(np.sqrt(np.mean(wheels.var(axis=0)))),
        "mesh_force_mean_n": float(mesh.mean()),
        "mesh_force_rms_dynamic_n": float(mesh.std()),
        "mesh_force_peak_frequency_hz": peak_frequency(mesh, fs, (1.0, min(500.0, fs / 2))),
        "carbody_acc_z_level_db": float(signal_level(np.asarray(steady["carbody_acc_z"], dtype=float))),
    }


def chatter_status(result: Result) -> str:
    """``"passed"``, ``"flagged from <t> s (<signal>)"`` or ``"not checked"``: the run's numerical chatter check
    (result attribute ``numerical_chatter_json``, docs/model.md "Numerical chatter check")."""
    from rackfem.simulation.stability import result_chatter

    check = result_chatter(result.attrs)
    if check is None or not check.get("available", False):
        return "not checked"
    if check["passed"]:
        return "passed"
    return f"flagged from {check['first_time_s']:.2f} s ({check['first_signal']})"


def sweep_table(points: list[SweepPoint], outcomes: list[RunOutcome]) -> list[dict]:
    """One row per run: speed, swept values, status, file, error, :func:`key_scalars` and the numerical chatter
    check (:func:`chatter_status`, ``numerical_chatter``)."""
    rows = []
    for p, o in zip(points, outcomes):
        row: dict = {"speed_kmh": p.speed_kmh, **p.overrides, "status": o.status, "file": o.path.name, "error": o.error}
        if o.status == "failed":
            row.update({name: math.nan for name in SCALAR_UNITS})
        else:
            result = Result.load(o.path)
            row.update(key_scalars(result))
            row["numerical_chatter"] = chatter_status(result)
        rows.append(row)
    return rows


def write_table(rows: list[dict], out_dir: str | Path) -> tuple[Path, Path]:
    """Write ``sweep.csv`` and ``sweep.json`` (atomically) into ``out_dir``; returns both paths."""
    out = Path(out_dir)
    columns = list(dict.fromkeys(k for row in rows for k in row))
    buf = io.StringIO()
    writer = csv.DictWriter(buf, fieldnames=columns, lineterminator="\n")
    writer.writeheader()
    writer.writerows(rows)
    csv_path, json_path = out / "sweep.csv", out / "sweep.json"
    atomic_write_text(csv_path, buf.getvalue())
    clean = [{k: (None if isinstance(v, float) and math.isnan(v) else v) for k, v in row.items()} for row in rows]
    atomic_write_text(json_path, json.dumps({"units": SCALAR_UNITS, "runs": clean}, indent=2))
    return csv_path, json_path


def run_sweep(scenario: Scenario, out_dir: str | Path, workers: int | None = None, scheduler: str | None = None,
              duration_s: float | None = None, progress: bool = True) -> list[dict]:
    """Run every combination of the scenario's sweep and write the table of key scalars.

    Result files go to ``out_dir/runs`` (finished runs found there are reused), the table to
    ``out_dir/sweep.csv`` and ``out_dir/sweep.json``. A failing run is a row with status
    ``failed`` and its error (also in ``runs/<file>.error.json``); the others go on.

    Parameters
    ----------
    scenario
        Resolved scenario with a ``[sweep]`` section.
    out_dir
        Output directory (created).
    workers, scheduler, progress
        As for :func:`~rackfem.campaigns.executor.run_campaign`.
    duration_s
        Recorded seconds per run; default ``study.duration_s``.

    Returns
    -------
    list of dict
        The table rows, in the order of :func:`sweep_points`.
    """
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    points = sweep_points(scenario, duration_s)
    log.info("sweep: %d run(s)", len(points))
    outcomes = run_campaign([p.spec for p in points], out / "runs", workers=workers, scheduler=scheduler, progress=progress)
    rows = sweep_table(points, outcomes)
    write_table(rows, out)
    return rows
