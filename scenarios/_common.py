"""Shared parts of the scenario scripts (not a scenario itself): command line, the validation-speed run, a moving mean."""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent


def moving_mean(x: np.ndarray, n: int) -> np.ndarray:
    """Centred moving mean over ``n`` samples, over fewer at the ends (no zero padding)."""
    k = np.ones(min(n, len(x)))
    return np.convolve(x, k, mode="same") / np.convolve(np.ones(len(x)), k, mode="same")


def parse(description: str, default_out: str, workers: bool = True, raw: bool = False) -> argparse.Namespace:
    """Arguments every scenario script takes: --duration (seconds recorded) and --out (directory);
    --workers for the scripts that run campaigns; ``raw``: print ``description`` as written (a docstring)."""
    ap = argparse.ArgumentParser(description=description, formatter_class=argparse.RawDescriptionHelpFormatter
                                 if raw else argparse.HelpFormatter)
    ap.add_argument("--duration", type=float, default=None, help="recorded seconds per run (default: the scenario's)")
    ap.add_argument("--out", default=default_out, help=f"output directory (default: {default_out})")
    if workers:
        ap.add_argument("--workers", type=int, default=None, help="worker processes for campaigns")
    return ap.parse_args()


def run_validation_speed(toml: Path, out_dir: Path, duration_s: float | None) -> tuple:
    """Two-stage run of ``toml`` at its first validation speed, saved as ``out_dir/run_<speed>kmh.h5``.

    Returns
    -------
    scenario, speed_kmh, result
        The loaded scenario, the speed (km/h) and the :class:`rackfem.results.file.Result`.
    """
    from rackfem.scenario import load_scenario
    from rackfem.simulation.run import run_two_stage

    scenario = load_scenario(toml)
    speed = scenario.study.validation_speeds_kmh[0]
    result = run_two_stage(scenario, speed / 3.6, duration_s)
    out_dir.mkdir(parents=True, exist_ok=True)
    result.save(out_dir / f"run_{speed:g}kmh.h5")
    return scenario, speed, result
