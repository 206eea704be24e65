"""Scenario script: the rack entry from adhesion running (see rack_entry.toml; docs/model.md, "Rack entry").

Run as is: `python scenarios/rack_entry.py` (5.6 s recorded: about 1.5 min of wall on a 2-core
machine). Writes to --out the result file run_10kmh.h5, report.png (over the distance past the entry
piece's start: the piece's deflection and the engagement depth; the tooth-top and push-down forces
beside the piece's spring law; the tooth force with its peak, the mass-spring impact estimate and
the rack's rated force; the traction on the wheels and on the pinion beside the gradient balance)
and numbers.json (the peaks, their closed-form references, the drop distance, the traction balance
before and after the handover, the rack safety indices), and prints a summary.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np

from _common import HERE, moving_mean, parse
from rackfem.analysis.rack_safety import working_depth_m
from rackfem.gear.mesh_force import PinionRackMesh
from rackfem.gear.rack_entry import ON_TOOTH_TOP, IN_GAP, drop_distance_m
from rackfem.scenario import load_scenario
from rackfem.simulation.drive import balance_tractive_force_n
from rackfem.simulation.run import run_two_stage

MEAN_S = 0.1  # moving means over whole periods of the tooth ripple (2.8 of them at 10 km/h) for the traction curves


def run(toml: Path, out_dir: Path, duration_s: float | None) -> dict:
    scenario = load_scenario(toml)
    e = scenario.rack_entry
    speed = scenario.study.validation_speeds_kmh[0]
    v = speed / 3.6
    result = run_two_stage(scenario, v, duration_s)
    out_dir.mkdir(parents=True, exist_ok=True)
    result.save(out_dir / f"run_{speed:g}kmh.h5")
    info = json.loads(result.attrs["rack_entry_json"])
    t = result.time
    # the pinion's position past the piece's start: the car body's travel from the start of the running stage (the
    # record's start) minus the chainage (the pinion moves with the car body to the mm of the suspensions' deflection)
    past = result["travelled_distance"] - e.entry_chainage_m
    region = result["rack_entry_region"]
    mesh = PinionRackMesh.from_parameters(scenario.rack, scenario.vehicle)
    h_w = working_depth_m(mesh.geometry)
    cos_a = mesh.cos_alpha
    balance = balance_tractive_force_n(scenario, v)
    r_w = scenario.contact.wheel_radius_m
    # the flank impact of a rigid pinion: the relative speed eps v cos(alpha) on the cycle-mean mesh stiffness
    dv = abs(e.speed_mismatch) * v * cos_a
    impact = dv * math.sqrt(mesh.table.mean_N_per_m * mesh.equivalent_mass_kg)
    spring_law = e.spring_preload_n + e.spring_stiffness_n_per_m * h_w * e.tooth_top_stiffness_n_per_m / (
        e.tooth_top_stiffness_n_per_m + e.spring_stiffness_n_per_m) - e.spring_preload_n * e.spring_stiffness_n_per_m / (
        e.tooth_top_stiffness_n_per_m + e.spring_stiffness_n_per_m)
    top = np.nonzero(region == ON_TOOTH_TOP)[0]
    dropped = top[-1] + 1 if len(top) else None  # the first sample in a gap after the tooth top
    t_a, t_e = info["arrival_time_s"], info["engagement_time_s"]
    before = (t >= result.attrs["run_in_s"]) & (t < t_a)
    t_h = t_e + e.handover_s
    after = t >= t_h + 0.2
    safety = json.loads(result.attrs["rack_safety_json"])
    numbers = {
        "speed_kmh": speed,
        "gradient_permille": scenario.track.gradient_permille,
        "phase_offset": e.phase_offset,
        "speed_mismatch": e.speed_mismatch,
        "working_depth_m": h_w,
        "arrival_time_s": t_a,
        "engagement_time_s": t_e,
        "drop_distance_m": float(past[dropped]) if dropped is not None and region[dropped] == IN_GAP else None,
        "drop_distance_closed_form_m": drop_distance_m(scenario, e.phase_offset, e.speed_mismatch),
        "max_piece_deflection_m": info["max_piece_deflection_m"],
        "max_push_down_force_n": info["max_push_down_force_n"],
        "max_top_force_n": info["max_top_force_n"],
        "push_down_spring_law_n": spring_law,
        "peak_tooth_force_n": info["peak_tooth_force_n"],
        "peak_tooth_force_time_s": info["peak_tooth_force_time_s"],
        "peak_tooth_force_distance_m": float(np.interp(info["peak_tooth_force_time_s"], t, past)),
        "impact_closed_form_n": impact,
        "piece_rise_speed_before_peak_m_per_s": _rise_speed(result, t, info["peak_tooth_force_time_s"]),
        "impact_relative_speed_m_per_s": dv,
        "mesh_equivalent_mass_kg": mesh.equivalent_mass_kg,
        "mesh_stiffness_mean_n_per_m": mesh.table.mean_N_per_m,
        "rack_rated_force_n": scenario.safety.rack_rated_force_n,
        "traction_balance_n": balance,
        "adhesion_traction_before_entry_n": float(np.mean(result["rack_entry_adhesion_torque"][before]) / r_w),
        "wheel_longitudinal_force_before_entry_n": float(np.mean(sum(result[f"wheel_{k}_longitudinal_force"][before]
                                                                      for k in range(1, 9)))),
        "mesh_force_after_handover_n": float(np.mean(result["pinion_mesh_force"][after])) if np.any(after) else None,
        "mesh_force_after_handover_window_s": float(t[after][-1] - t[after][0]) if np.count_nonzero(after) > 1 else 0.0,
        "mesh_force_balance_n": balance / cos_a,
        "min_wheel_load_n": float(min(np.min(result[f"wheel_{k}_normal_force"][t >= result.attrs["run_in_s"]]) for k in range(1, 9))),
        "rack_safety": safety,
        "wall_time_s": float(result.attrs["wall_time_s"]),
    }
    (out_dir / "numbers.json").write_text(json.dumps(numbers, indent=2))
    plot(out_dir / "report.png", result, past, numbers, scenario, h_w, cos_a, r_w)
    return numbers


def _rise_speed(result, t: np.ndarray, t_peak: float, window_s: float = 0.02) -> float:
    """The entry piece's largest upward speed over ``window_s`` before ``t_peak`` (m/s; from the 5 kHz deflection)."""
    w = (t >= t_peak - window_s) & (t <= t_peak)
    rate = -np.gradient(result["rack_entry_piece_deflection"], t)
    return float(np.max(rate[w])) if np.any(w) else math.nan


def plot(path: Path, result, past, numbers: dict, scenario, h_w: float, cos_a: float, r_w: float) -> None:
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    e = scenario.rack_entry
    fig = Figure(figsize=(9, 11), constrained_layout=True)
    FigureCanvasAgg(fig)
    ax = fig.subplots(4, 1)
    keep = past >= -1.0
    d = past[keep]
    for a in ax[:3]:  # the entry itself; the handover over the whole record below
        a.sharex(ax[0])
    ax[0].set_xlim(-0.5, e.piece_length_m + 0.5)
    n = max(1, int(round(MEAN_S * result.sample_rate_hz)))
    ax[0].plot(d, result["rack_entry_piece_deflection"][keep] * 1e3, label="entry piece pushed down")
    ax[0].plot(d, result["rack_entry_engagement_depth"][keep] * 1e3, label="engagement depth (pinion tip below the tooth tops)")
    ax[0].axhline(h_w * 1e3, ls="--", color="k", lw=0.8, label=f"working depth {h_w * 1e3:.1f} mm")
    ax[0].set_ylabel("mm")
    ax[1].plot(d, result["rack_entry_top_force"][keep] / 1e3, label="tooth-top force (pinion tip on a tooth top)")
    ax[1].plot(d, result["rack_entry_push_down_force"][keep] / 1e3, "--", label="push-down force on the piece (top + flanks)")
    ax[1].axhline(numbers["push_down_spring_law_n"] / 1e3, ls=":", color="k", lw=1.0,
                  label=f"spring law F_0 + k h_w = {numbers['push_down_spring_law_n'] / 1e3:.1f} kN")
    ax[1].set_ylabel("kN")
    fn = result["pinion_mesh_force"][keep]
    ax[2].plot(d, fn / 1e3, lw=0.3, color="0.6", label="normal tooth force (flanks)")
    ax[2].plot(d, moving_mean(fn, n) / 1e3, label=f"its {MEAN_S:g} s moving mean")
    ax[2].plot([numbers["peak_tooth_force_distance_m"]], [numbers["peak_tooth_force_n"] / 1e3], "rv",
               label=f"peak {numbers['peak_tooth_force_n'] / 1e3:.1f} kN (step rate)")
    ax[2].axhline(numbers["impact_closed_form_n"] / 1e3, ls=":", color="r", lw=1.0,
                  label=f"rigid-pinion impact dv sqrt(k m_eq) = {numbers['impact_closed_form_n'] / 1e3:.1f} kN")
    ax[2].axhline(numbers["mesh_force_balance_n"] / 1e3, ls="--", color="k", lw=0.8,
                  label=f"(G + R) / cos(alpha) = {numbers['mesh_force_balance_n'] / 1e3:.1f} kN")
    ax[2].axhline(numbers["rack_rated_force_n"] / 1e3, ls="-.", color="m", lw=0.8,
                  label=f"rated {numbers['rack_rated_force_n'] / 1e3:.0f} kN")
    ax[2].set_ylabel("kN")
    wheels = result["rack_entry_adhesion_torque"][keep] / r_w
    ax[3].plot(d, moving_mean(wheels, n) / 1e3, label="on the wheels: adhesion torque / r_w")
    ax[3].plot(d, moving_mean(fn * cos_a, n) / 1e3, label="on the pinion: tooth force cos(alpha), moving mean")
    ax[3].axhline(numbers["traction_balance_n"] / 1e3, ls="--", color="k", lw=0.8,
                  label=f"G + R = {numbers['traction_balance_n'] / 1e3:.1f} kN")
    ax[3].set_ylabel("traction (kN)")
    ax[2].set_xlabel("pinion position past the start of the entry piece (m)")
    ax[3].set_xlabel("pinion position past the start of the entry piece (m), the whole record")
    sp = ax[3].twinx()
    sp.plot(d, result["train_speed"][keep] * 3.6, color="0.4", lw=0.8)
    sp.set_ylabel("train speed (km/h, grey)")
    for a in ax:
        a.axvspan(0.0, e.ramp_length_m, color="0.9", zorder=0)
        a.axvline(e.piece_length_m, color="0.5", lw=0.8)
        a.grid(alpha=0.3)
        a.legend(fontsize=7, loc="center right" if a is ax[3] else "upper right")
    ax[0].text(0.05, 0.5 * h_w * 1e3, "ramp", fontsize=7)
    ax[0].text(e.piece_length_m - 0.05, 0.5 * h_w * 1e3, "end of the piece", fontsize=7, ha="right")
    fig.suptitle(scenario.name, fontsize=10)
    fig.savefig(path, dpi=110)


if __name__ == "__main__":
    args = parse(__doc__, "rackfem-out/rack_entry", workers=False, raw=True)
    numbers = run(HERE / "rack_entry.toml", Path(args.out), args.duration)
    s = numbers["rack_safety"]
    print(f"{numbers['speed_kmh']:g} km/h, phase {numbers['phase_offset']:g} pitch, pinion {100 * numbers['speed_mismatch']:g} % fast")
    print(f"  push-down: piece {numbers['max_piece_deflection_m'] * 1e3:.1f} mm down (working depth {numbers['working_depth_m'] * 1e3:.1f} mm), "
          f"force {numbers['max_push_down_force_n'] / 1e3:.1f} kN (spring law {numbers['push_down_spring_law_n'] / 1e3:.1f} kN)")
    drop = numbers["drop_distance_m"]
    print(f"  tooth into a gap {drop if drop is None else round(drop, 3)} m past the piece's start (closed form "
          f"{numbers['drop_distance_closed_form_m']:.3f} m)")
    print(f"  tooth-top force max {numbers['max_top_force_n'] / 1e3:.1f} kN (spring law {numbers['push_down_spring_law_n'] / 1e3:.1f} kN)")
    print(f"  peak tooth force {numbers['peak_tooth_force_n'] / 1e3:.1f} kN at {numbers['peak_tooth_force_distance_m']:.2f} m, the piece "
          f"rising at up to {numbers['piece_rise_speed_before_peak_m_per_s']:.2f} m/s just before (rigid-pinion impact at the overspeed alone "
          f"{numbers['impact_closed_form_n'] / 1e3:.1f} kN; rated {numbers['rack_rated_force_n'] / 1e3:.0f} kN)")
    after = numbers["mesh_force_after_handover_n"]
    print(f"  traction before the entry {numbers['adhesion_traction_before_entry_n'] / 1e3:.2f} kN on the wheels, after the handover "
          f"{'-' if after is None else f'{after / 1e3:.2f}'} kN tooth force (balance {numbers['traction_balance_n'] / 1e3:.2f} / "
          f"{numbers['mesh_force_balance_n'] / 1e3:.2f} kN)")
    print(f"wrote {args.out}")
