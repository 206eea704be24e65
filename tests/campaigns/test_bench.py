"""The benchmark's plain implicit step is a correct integrator (not a timing test)."""

from __future__ import annotations

import pytest

from rackfem.campaigns.bench import (bench_plain_newmark, contact_predictors, coupling_schemes, fixed_cost,
                                     format_fixed_cost)


def test_plain_newmark_keeps_the_static_track_at_rest():
    """Started in the static solution under gravity, the pre-factorised Newmark step must stay
    there: the drift after 20 steps is round-off (below 1e-12 m against static deflections of
    about 1e-4 m), which checks the banded factorisation and the RCM permutation."""
    r = bench_plain_newmark(duration_s=0.002)
    assert r["ok"]
    assert r["bandwidth"] < 100
    assert r["max_drift_from_static_m"] < 1e-12


def test_schemes_listed():
    assert "staggered" in coupling_schemes()


def test_predictors_listed():
    """``rackfem bench`` times every staggered predictor back to back: every value of solver.contact_predictor."""
    assert contact_predictors() == ("half_step", "taylor", "mesh_full_step")


@pytest.mark.slow
def test_fixed_cost_is_split_into_its_parts():
    """``rackfem bench --fixed-cost``: the wall from process start to the first step of stage 2 is the
    sum of its parts (start-up and imports, build, stage 1, start of stage 2; each measured in the
    child process, so the sum is exact to round-off), each part is positive, stage 1 simulated time
    and the wall are reported, and the printed line names the parts. Not a timing test (two child
    processes of the rigid default, about 10 s each)."""
    fc = fixed_cost()
    parts = fc["startup_s"] + fc["build_s"] + fc["stage1_s"] + fc["stage2_start_s"]
    assert parts == pytest.approx(fc["fixed_s"], abs=1e-6)
    assert min(fc["startup_s"], fc["build_s"], fc["stage1_s"]) > 0.0 and fc["stage2_start_s"] >= 0.0
    assert fc["stage1_simulated_s"] > 0.0 and fc["fixed_cpu_s"] > 0.0
    line = format_fixed_cost("rigid", fc)
    assert all(word in line for word in ("start-up and imports", "build", "stage 1", "start of stage 2", "load"))
