"""The rack entry in a run (rackfem.simulation.rack_entry): adhesion running, the handover, the checks of the inputs.

Each test states its tolerance and why. Hand calculation: at constant speed the traction is the
gradient force plus the running resistance, ``G + R = M g sin(theta) + R(v)``; on the wheels before
the entry, on the pinion after the handover (normal tooth force ``(G + R) / cos(alpha)``).
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from rackfem.errors import ScenarioError
from rackfem.scenario import apply_overrides, default_scenario
from rackfem.simulation.drive import balance_tractive_force_n

SMOOTH = {"track_spectrum": "none", "rail_roughness": "none", "wheel_roughness": "none", "rack_pitch_error_std_m": 0.0}
SPEED = 20.0 / 3.6


def _moving_mean(x: np.ndarray, n: int) -> np.ndarray:
    return np.convolve(x, np.ones(n) / n, "same")


@pytest.mark.slow
def test_matched_entry_hands_the_traction_over_to_the_pinion():
    """Phase 0 (a tooth centred in a gap), no speed mismatch, the default 3 s handover, 120 per mille, 20 km/h (about 40 s).

    * before the arrival: no tooth force; the mean adhesion torque / r_w and the mean sum of the wheels' longitudinal
      forces equal G + R within 1 % (the window holds about one period of the train's 2 Hz surge on its links, whose
      amplitude is about 1.5 % of the balance: its mean over the window stays well within 1 %; measured 0.06 % and
      0.13 %);
    * during the handover the pinion and the wheels together carry G + R: the 0.2 s mean of F_mesh cos(alpha) plus
      the adhesion torque / r_w within 5 % (the surge's inertia force, measured up to 1.4 %), and the 0.2 s mean of
      the mesh force never exceeds its final value by more than 2 % (no overshoot; measured 0.4 %);
    * after the handover the mean normal tooth force over 1 s equals (G + R) / cos(alpha) within 1 % (measured 0.11 %).
    """
    from rackfem.simulation.run import run_two_stage

    s = apply_overrides(default_scenario(), {"rack_entry": {"enabled": True, "phase_offset": 0.0, "speed_mismatch": 0.0},
                                             "irregularity": SMOOTH}, "test")
    r = run_two_stage(s, SPEED, duration_s=4.9)
    info = json.loads(r.attrs["rack_entry_json"])
    sg = r.signals
    t, mesh = sg["time"], sg["pinion_mesh_force"]
    adhesion = sg["rack_entry_adhesion_torque"]
    balance = balance_tractive_force_n(s, SPEED)
    r_w = s.contact.wheel_radius_m
    cos_a = math.cos(math.radians(s.rack.pressure_angle_deg))
    assert info["engaged"] and info["max_top_force_n"] == 0.0
    t_a, t_e = info["arrival_time_s"], info["engagement_time_s"]
    t_h = t_e + s.rack_entry.handover_s
    before = (t >= 0.0) & (t < t_a)
    assert np.all(mesh[before] == 0.0)
    wheels = sum(sg[f"wheel_{k}_longitudinal_force"] for k in range(1, 9))
    assert np.mean(adhesion[before]) / r_w == pytest.approx(balance, rel=0.01)
    assert np.mean(wheels[before]) == pytest.approx(balance, rel=0.01)
    n = int(round(0.2 / (t[1] - t[0])))
    mm, am = _moving_mean(mesh, n), _moving_mean(adhesion, n)
    final = (t >= t_h + 0.2) & (t <= t_h + 1.2)
    assert t[final][-1] - t[final][0] > 0.99
    f_final = float(np.mean(mesh[final]))
    assert f_final == pytest.approx(balance / cos_a, rel=0.01)
    during = (t > t_e + 0.1) & (t < t_h + 1.0)
    share = (mm[during] * cos_a + am[during] / r_w) / balance - 1.0
    assert np.max(np.abs(share)) < 0.05
    assert np.max(mm[during]) < 1.02 * f_final


@pytest.mark.parametrize("overrides,key", [
    ({"spring_stiffness_n_per_m": 0.0}, "rack_entry.spring_stiffness_n_per_m"),
    ({"ramp_length_m": 4.0}, "rack_entry.ramp_length_m"),
    ({"speed_mismatch": 0.005}, "rack_entry.speed_mismatch"),
    ({"adhesion_wheelsets": [1, 5]}, "rack_entry.adhesion_wheelsets"),
])
def test_bad_entry_inputs_name_the_key(overrides, key):
    """A piece stiffness <= 0, a ramp longer than the piece, a mismatch too small to reach a gap within the piece
    (7.7 m needed at 0.5 %, from the tooth top), an unknown wheelset: a ScenarioError naming the key."""
    with pytest.raises(ScenarioError) as err:
        apply_overrides(default_scenario(), {"rack_entry": {"enabled": True, **overrides}}, "bad.toml")
    assert err.value.key == key and "bad.toml" in str(err.value)


@pytest.mark.parametrize("overrides,key", [
    ({"solver": {"coupling": "linearised"}}, "solver.coupling"),
    ({"vehicle": {"pinion_count": 2}}, "vehicle.pinion_count"),
    ({"drive": {"mode": "speed_control"}}, "drive.mode"),
    ({"flex": {"wheelsets": "flexible"}}, "flex.wheelsets"),
    ({"track": {"alignment": [{"type": "straight", "length_m": 10.0}, {"type": "curve", "radius_m": 300.0, "length_m": 50.0}]}},
     "track.alignment"),
])
def test_unsupported_models_with_the_entry_name_the_key(overrides, key):
    """The entry is modelled with the staggered coupling, one rigid pinion on a wheelset, rigid wheelsets, the prescribed
    motor and a straight plan: anything else is refused, naming the key."""
    with pytest.raises(ScenarioError) as err:
        apply_overrides(default_scenario(), {"rack_entry": {"enabled": True}, **overrides}, "bad.toml")
    assert err.value.key == key


def test_entry_within_the_run_in_is_refused():
    """The piece must lie beyond the run-in (solver.run_in_s at the run's speed): else a ScenarioError before any build."""
    from rackfem.simulation.run import run_two_stage

    s = apply_overrides(default_scenario(), {"rack_entry": {"enabled": True, "entry_chainage_m": 0.5}}, "bad.toml")
    with pytest.raises(ScenarioError) as err:
        run_two_stage(s, SPEED, duration_s=0.1)
    assert err.value.key == "rack_entry.entry_chainage_m"


def test_handover_torques_sum_to_the_balance():
    """Before the engagement the adhesion controller at the reference speed holds its preset balance torque (G + R) r_w;
    after it the adhesion torque fades as the motor's feed-forward rises: wheels plus pinion carry G + R at every
    instant (round-off, rel 1e-12). The prescribed motor runs eps fast."""
    from rackfem.simulation.rack_entry import AdhesionDrive, entry_drive, half_cosine

    s = apply_overrides(default_scenario(), {"rack_entry": {"enabled": True}}, "test")
    balance = balance_tractive_force_n(s, SPEED)
    r_w = s.contact.wheel_radius_m
    drive = entry_drive(s, SPEED, 0.35014087480216977)
    drive.t_run_start_s = 0.0
    assert drive.omega(0.5) == pytest.approx(1.02 * SPEED / drive.r_p, rel=1e-15)
    assert drive.angle(0.5) == pytest.approx(0.5 * 1.02 * SPEED / drive.r_p, rel=1e-15)
    adhesion = AdhesionDrive(1.0e5, 2.0e5, [3], [1], s.rack_entry.handover_s)
    adhesion.start(balance * r_w, SPEED)
    t_e, h = 1.0, 1.0e-4
    for t in np.arange(0.0, t_e, 0.1):
        assert adhesion.step(SPEED, h, t, t_e) == pytest.approx(balance * r_w, rel=1e-12)
    for t in np.linspace(t_e, t_e + s.rack_entry.handover_s + 0.5, 11):
        total = adhesion.step(SPEED, h, t, t_e) / r_w + half_cosine(t - t_e, drive.handover_s) * drive.feed_forward_n_m / drive.r_p
        assert total == pytest.approx(balance, rel=1e-12)


def test_disabled_entry_leaves_the_run_bit_identical():
    """With ``rack_entry.enabled = false`` the other rack-entry keys do nothing: a short default run with every one of
    them changed is bit-identical to the default run (exact equality of every signal), and the system has no entry
    piece (about 12 s). The default run itself was compared with the model before the entry: all 64 signals of a
    0.15 s run bit-identical (docs/model.md, "Rack entry")."""
    from rackfem.simulation.run import run_two_stage

    short = {"solver": {"run_in_s": 0.02}}
    base = apply_overrides(default_scenario(), short, "test")
    other = apply_overrides(base, {"rack_entry": {"entry_chainage_m": 0.01, "piece_length_m": 9.0, "ramp_length_m": 0.2,
                                                  "piece_mass_kg": 1.0, "spring_stiffness_n_per_m": 1.0, "spring_preload_n": 0.0,
                                                  "phase_offset": 0.3, "speed_mismatch": -0.05, "handover_s": 0.1,
                                                  "adhesion_wheelsets": [2]}}, "test")
    a = run_two_stage(base, SPEED, duration_s=0.03)
    b = run_two_stage(other, SPEED, duration_s=0.03)
    assert "rack_entry_json" not in a.attrs and "rack_entry_piece_deflection" not in a.signals
    assert a.signals.keys() == b.signals.keys()
    for name in a.signals:
        np.testing.assert_array_equal(a[name], b[name], err_msg=name)
