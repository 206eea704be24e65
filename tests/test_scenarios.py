"""Every scenario script runs as is (shortened with --duration) and gives its named quantity.

Like scikit-fem's test_examples: each script is executed in a subprocess and one number it
writes is checked against physics.
"""

from __future__ import annotations

import json
import math
import subprocess
import sys
from pathlib import Path

import pytest

from rackfem.cli.main import main

SCENARIOS = Path(__file__).resolve().parents[1] / "scenarios"


def run_script(name: str, out: Path, *args: str) -> None:
    proc = subprocess.run([sys.executable, str(SCENARIOS / name), "--out", str(out), *args], capture_output=True, text=True,
                          timeout=1200, cwd=SCENARIOS)
    assert proc.returncode == 0, proc.stderr[-3000:]


@pytest.mark.parametrize("toml", sorted(p.name for p in SCENARIOS.glob("*.toml")))
def test_scenario_files_are_valid(toml):
    assert main(["check", str(SCENARIOS / toml)]) == 0


@pytest.mark.parametrize("script, speed", [("rated_speed.py", 20.0), ("limit_speed.py", 30.0)])
def test_single_speed_scripts(tmp_path, script, speed):
    """Mean mesh force within 2 % of the statics on the gradient; mesh-force peak at a harmonic of
    v / p within one frequency line (with the pinion on its wheelset the harmonic nearest the
    150-210 Hz mesh mode can dominate, tests/simulation/test_run.py).

    The record is 2 s: on the default excited track the mesh force fluctuates at the car body's
    low frequencies, and the mean of a 0.3 s record at 30 km/h was measured 4.5 % below the statics,
    while 2.5 s quarters of a 10 s record stay within 0.6 %."""
    duration_s = 2.0
    run_script(script, tmp_path, "--duration", str(duration_s))
    numbers = json.loads((tmp_path / "numbers.json").read_text())
    assert numbers["speed_kmh"] == speed
    assert numbers["mean_mesh_force_n"] == pytest.approx(numbers["expected_mean_mesh_force_n"], rel=0.02)
    order = max(1, round(numbers["mesh_force_peak_frequency_hz"] / numbers["mesh_frequency_hz"]))
    assert abs(numbers["mesh_force_peak_frequency_hz"] - order * numbers["mesh_frequency_hz"]) <= 1 / duration_s + 1e-9
    assert (tmp_path / "time_histories.png").stat().st_size > 10_000
    assert list(tmp_path.glob("run_*.h5"))


def test_otpa_study_script(tmp_path):
    """The OTPA study end to end, short: path shares (OTPA and true) sum to 100 %, figures exist."""
    run_script("otpa_study.py", tmp_path, "--duration", "0.25", "--workers", "2")
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert set(summary["validation"]) == {"20kmh", "30kmh"}
    for v in summary["validation"].values():
        assert sum(v["otpa_path_shares_percent"]) == pytest.approx(100.0, abs=1e-6)
        assert sum(v["true_path_shares_percent"]) == pytest.approx(100.0, abs=1e-6)
    for fig in ("fig10_target_20kmh.png", "fig11_contributions_30kmh.png", "fig12_path_shares_20kmh.png", "fig16_17_pinion_30kmh.png"):
        assert (tmp_path / fig).stat().st_size > 10_000


def test_mesh_refinement_script(tmp_path):
    """The mesh-refinement study script on the coarse level (the full three-level study is the
    slow test in test_flex.py): full and reduced wheelset agree within 2 % below 500 Hz."""
    proc = subprocess.run([sys.executable, str(SCENARIOS / "mesh_refinement.py"), "--levels", "coarse", "--out", str(tmp_path)],
                          capture_output=True, text=True, timeout=1200, cwd=SCENARIOS,
                          env={**__import__("os").environ, "RACKFEM_CACHE": str(tmp_path / "cache")})
    assert proc.returncode == 0, proc.stderr[-3000:]
    study = json.loads((tmp_path / "mesh_study_wheelset.json").read_text())
    row = study["rows"][0]
    assert row["max_abs_dev_below_500hz"] < 0.02
    assert 100.0 < row["first_bending_full_hz"] < 160.0
    assert 100.0 < row["response_wheel_force_rms_n"] < 20_000.0  # a dynamic wheel force of the flexible train ran


def test_gradient_transition_script(tmp_path):
    """The 120 per mille to level transition, shortened to 1 s (the front bogie enters the crest): the
    window means of the mesh force follow the quasi-static balance of the bodies at their chainages
    within 0.5 % and the wheel loads within 0.1 % (tests/simulation/test_alignment_loads.py measures both over a
    whole crest), the safety indices are in numbers.json and the report figure is written."""
    run_script("gradient_transition.py", tmp_path, "--duration", "1.0")
    numbers = json.loads((tmp_path / "numbers.json").read_text())
    assert numbers["speed_kmh"] == 20.0 and numbers["vertical_curve_radius_m"] == -500.0
    assert numbers["mesh_force_max_rel_deviation"] < 5e-3
    assert numbers["normal_load_max_rel_deviation"] < 1e-3
    s = numbers["rack_safety"]
    assert s["climb_out"]["passed"] and s["engagement"]["available"] and s["tooth_force"]["passed"]
    assert numbers["engagement_depth_min_m"] == pytest.approx(s["engagement"]["depth_min_m"], abs=1e-12)
    assert (tmp_path / "report.png").stat().st_size > 10_000


@pytest.mark.slow
def test_rack_entry_script(tmp_path):
    """The rack entry (slow: 23 s of wall), shortened to 1.6 s (the tooth rides onto a tooth top, slides 1.93 m over it and drops into a gap at
    1.64 s): the tooth reaches the gap where the drift of its phase says (within 1 %: the car body's travel stands for the
    pinion's, 5 kHz samples), the tooth-top force is the piece's spring law F_0 + k h_w within 2 % (the sliding's dynamics,
    measured 0.7 %), the adhesion traction before the entry is G + R within 1 %, the peak tooth force lies below the rated
    force, and the report figure is written."""
    run_script("rack_entry.py", tmp_path, "--duration", "1.6")
    n = json.loads((tmp_path / "numbers.json").read_text())
    assert n["speed_kmh"] == 10.0 and n["phase_offset"] == 0.5
    assert n["drop_distance_m"] == pytest.approx(n["drop_distance_closed_form_m"], rel=0.01)
    assert n["max_top_force_n"] == pytest.approx(n["push_down_spring_law_n"], rel=0.02)
    assert n["adhesion_traction_before_entry_n"] == pytest.approx(n["traction_balance_n"], rel=0.01)
    assert 0.0 < n["peak_tooth_force_n"] < n["rack_rated_force_n"]
    assert n["rack_safety"]["rack_entry"]["engaged"]


def test_tightest_curve_script(tmp_path):
    """The tightest-curve scenario, shortened to 1 s (the flanges hold the wheelsets from the start; the car body
    still swings laterally at its 1 Hz mode). Newton's law across the track over the last 0.5 s: the sum of the
    lateral wheel forces is the car body's mass times its recorded lateral acceleration plus the other bodies'
    mass times the closed-form a_q = v_h^2 cos(phi) / R - g cos(theta) sin(phi) (their own lateral accelerations
    are small with the wheelsets at the flanges), within 1 % of M a_q (measured 0.08 %); normal to it the wheel
    forces and the mesh's F_z are M (g cos(theta) cos(phi) + v_h^2 sin(phi) / R) within 0.2 % (measured 0.03 %;
    the gradient case's wheel loads agree to 0.1 %). The leading wheelset runs against the outer rail's flange
    (displaced beyond the flange clearance), the Y/Q of the report are the EN 14363 ones of rack_safety, the
    radius respects the line's minimum and the report figure is written."""
    from rackfem.scenario import load_scenario

    run_script("tightest_curve.py", tmp_path, "--duration", "1.0")
    numbers = json.loads((tmp_path / "numbers.json").read_text())
    scenario = load_scenario(SCENARIOS / "tightest_curve.toml")
    assert numbers["speed_kmh"] == 30.0 and numbers["radius_m"] >= scenario.track.min_curve_radius_m
    assert numbers["cant_m"] <= scenario.track.max_cant_m
    assert abs(numbers["lateral_balance_rel_deviation"]) < 0.01
    assert abs(numbers["normal_balance_rel_deviation"]) < 2e-3
    assert numbers["wheelset_lateral_steady_m"][0] < -numbers["flange_clearance_m"]
    assert {"wheelset": 1, "wheel": 2, "rail": "right (outer)"} in numbers["flange_contact"]
    s = numbers["rack_safety"]
    assert numbers["y_over_q_2m_max_abs_per_wheel"] == pytest.approx(s["y_over_q"]["max_abs_per_wheel"], rel=1e-9)
    assert numbers["nadal_limit"] == pytest.approx(s["y_over_q"]["nadal_limit"])
    assert (tmp_path / "report.png").stat().st_size > 10_000


def test_curve_entry_script(tmp_path):
    """The entry into the line's tightest curve (R = 60 m), shortened to 2 s (the front bogie 5 m into the 35 m
    transition, the car body entering it). Newton's law across the track along the entry, with the curve's a_q at
    every body's own chainage (rackfem.simulation.alignment_loads, transitions): the sum of the lateral wheel forces
    against the car body's mass times its recorded lateral acceleration plus the other bodies' masses times a_q and
    their own lateral accelerations, 0.1 s means within 5 % of the largest M |a_q| (measured 2.3 %; the
    bogies' own lateral accelerations are not recorded, their wheelsets' mean stands for them;
    tests/simulation/test_curving.py: 2.8 % on R = 300 m). The front bogie's twist is the cant ramp's 55 mm / 35 m
    over the 2.4 m wheelbase (exact on the linear ramp; the chainage is horizontal), the leading wheelset reaches the
    outer flange, and the report figure is written."""
    run_script("curve_entry.py", tmp_path, "--duration", "2.0")
    numbers = json.loads((tmp_path / "numbers.json").read_text())
    assert numbers["speed_kmh"] == 30.0 and numbers["radius_m"] == 60.0 and numbers["cant_m"] == 0.055
    assert numbers["lateral_balance_max_rel_deviation"] < 0.05
    # the 2.4 m along the inclined track are 2.4 cos(theta) of horizontal chainage on 120 per mille
    assert numbers["twist_front_bogie_max_m"] == pytest.approx(0.055 / 35.0 * 2.4 * math.cos(math.atan(0.12)), rel=1e-6)
    assert numbers["wheelset_lateral_min_m"][0] < -numbers["flange_clearance_m"]
    assert (tmp_path / "report.png").stat().st_size > 10_000
