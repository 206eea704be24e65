"""Benchmark script: wall seconds per simulated second of the track and the rigid train.

Equivalent to ``rackfem bench``; see :mod:`rackfem.campaigns.bench` and :mod:`rackfem.cli.bench`. Usage:
``python benchmarks/bench_track.py [--duration S]``.
"""

import argparse

import rackfem  # noqa: F401  (selects Exudyn's fast build before exudyn is imported)
from rackfem.cli.bench import report

if __name__ == "__main__":
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--duration", type=float, default=0.5, help="simulated seconds per case")
    raise SystemExit(report(ap.parse_args().duration))
