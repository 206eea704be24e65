"""Scenario script: the transition from 120 per mille to level (see gradient_transition.toml).

Run as is: `python scenarios/gradient_transition.py` (14 s recorded: about 2.5 min of wall on a
2-core machine). Writes to --out the result file run_20kmh.h5, report.png (the gradient under the
train, the mesh force, the engagement depth and the wheel loads over the distance travelled, each
beside its quasi-static value) and numbers.json (the rack safety indices and the agreement with the
quasi-static balance), and prints a summary.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np

from _common import HERE, moving_mean, parse
from rackfem.analysis.rack_safety import engagement_limit_m, working_depth_m
from rackfem.gear.strub import StrubGeometry
from rackfem.scenario import load_scenario
from rackfem.simulation.alignment_loads import quasi_static_train_forces
from rackfem.simulation.run import run_two_stage

WINDOW_S = 0.5  # means over whole mesh periods (13.9 of them at 20 km/h): the tooth ripple averages out


def window_means(x: np.ndarray, n: int) -> np.ndarray:
    """Means of consecutive windows of ``n`` samples (the incomplete last one dropped)."""
    k = len(x) // n
    return x[: k * n].reshape(k, n).mean(axis=1)


def run(toml: Path, out_dir: Path, duration_s: float | None) -> dict:
    scenario = load_scenario(toml)
    speed = scenario.study.validation_speeds_kmh[0]
    result = run_two_stage(scenario, speed / 3.6, duration_s)
    out_dir.mkdir(parents=True, exist_ok=True)
    result.save(out_dir / f"run_{speed:g}kmh.h5")
    keep = result.time >= result.attrs["run_in_s"] - 1e-12  # as rackfem.analysis.rack_safety
    t = result.time
    qs = quasi_static_train_forces(scenario, t, result["train_speed"])
    fn = result["pinion_mesh_force"]
    normal = sum(result[f"wheel_{k}_normal_force"] for k in range(1, 9)) + result["pinion_mesh_force_z"]
    geometry = StrubGeometry.from_rack_parameters(scenario.rack)
    depth = working_depth_m(geometry) - result["pinion_lift"]
    n = max(1, int(round(WINDOW_S * result.sample_rate_hz)))
    i0 = int(np.argmax(keep))
    w_fn, w_fn_qs = window_means(fn[i0:], n), window_means(qs["mesh_normal_force_n"][i0:], n)
    w_n, w_n_qs = window_means(normal[i0:], n), window_means(qs["normal_load_n"][i0:], n)
    safety = json.loads(result.attrs["rack_safety_json"])
    radius = next((float(r["radius_m"]) for r in scenario.track.alignment if r.get("type") == "vertical_curve"), math.inf)
    numbers = {
        "speed_kmh": speed,
        "vertical_curve_radius_m": radius,
        "travel_m": float(qs["travel_m"][-1]),
        "gradient_under_train_permille_start_end": [float(qs["gradient_permille"][i0]), float(qs["gradient_permille"][-1])],
        "window_s": WINDOW_S,
        "mesh_force_window_means_n": w_fn.tolist(),
        "mesh_force_quasi_static_n": w_fn_qs.tolist(),
        "mesh_force_max_rel_deviation": float(np.max(np.abs(w_fn / w_fn_qs - 1.0))) if len(w_fn) else None,
        "mesh_force_max_abs_deviation_n": float(np.max(np.abs(w_fn - w_fn_qs))) if len(w_fn) else None,
        "normal_load_max_rel_deviation": float(np.max(np.abs(w_n / w_n_qs - 1.0))) if len(w_n) else None,
        "min_wheel_load_n": float(min(np.min(result[f"wheel_{k}_normal_force"][keep]) for k in range(1, 9))),
        "engagement_depth_min_m": float(np.min(depth[keep])),
        "rack_safety": safety,
        "wall_time_s": float(result.attrs["wall_time_s"]),
    }
    (out_dir / "numbers.json").write_text(json.dumps(numbers, indent=2))
    plot(out_dir / "report.png", qs, t, keep, fn, normal, depth, result, geometry, scenario, speed)
    return numbers


def plot(path: Path, qs: dict, t, keep, fn, normal, depth, result, geometry, scenario, speed) -> None:
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(9, 10), constrained_layout=True)
    FigureCanvasAgg(fig)
    ax = fig.subplots(4, 1, sharex=True)
    d = qs["travel_m"]
    n = max(1, int(round(WINDOW_S * result.sample_rate_hz)))
    ax[0].plot(d, qs["gradient_permille"], label="under the train (mass-weighted)")
    ax[0].plot(d, qs["pinion_gradient_permille"], "--", label="under the pinion")
    ax[0].set_ylabel("gradient (per mille)")
    ax[1].plot(d[keep], fn[keep] / 1e3, lw=0.3, color="0.7", label="normal tooth force")
    ax[1].plot(d[keep], moving_mean(fn[keep], n) / 1e3, label=f"its {WINDOW_S:g} s moving mean")
    ax[1].plot(d, qs["mesh_normal_force_n"] / 1e3, "--", label="quasi-static (sum m g sin(theta) + R) / cos(alpha)")
    ax[1].set_ylabel("mesh force (kN)")
    limit = engagement_limit_m(geometry, scenario.safety.min_contact_ratio)
    ax[2].plot(d[keep], depth[keep] * 1e3, label=f"engagement depth (working depth - pinion_lift); limit {limit * 1e3:.1f} mm "
               f"(contact ratio {scenario.safety.min_contact_ratio:g}), off the scale")
    ax[2].axhline(working_depth_m(geometry) * 1e3, ls="--", color="k", lw=0.8, label="working depth (nominal, pinion_lift = 0)")
    ax[2].set_ylabel("engagement depth (mm)")
    for ws in range(1, 5):
        q = result[f"wheel_{2 * ws - 1}_normal_force"] + result[f"wheel_{2 * ws}_normal_force"]
        ax[3].plot(d[keep], moving_mean(q[keep], n) / 1e3, label=f"wheelset {ws}")
    ax[3].plot(d[keep], moving_mean(normal[keep], n) / 4e3, "k", lw=1.2, label="all wheels + mesh F_z, / 4")
    ax[3].plot(d, qs["normal_load_n"] / 4e3, "k--", lw=0.8, label="quasi-static sum m (g cos(theta) + v^2 kappa) / 4")
    ax[3].set_ylabel("wheelset load (kN)")
    ax[3].set_xlabel("distance travelled (m)")
    for a in ax:
        a.grid(alpha=0.3)
        a.legend(fontsize=7)
    fig.suptitle(scenario.name if f"{speed:g} km/h" in scenario.name else f"{scenario.name}: {speed:g} km/h")
    fig.savefig(path, dpi=110)


if __name__ == "__main__":
    args = parse(__doc__, "rackfem-out/gradient_transition", workers=False, raw=True)
    numbers = run(HERE / "gradient_transition.toml", Path(args.out), args.duration)
    s = numbers["rack_safety"]
    g0, g1 = numbers["gradient_under_train_permille_start_end"]
    q0 = numbers["mesh_force_quasi_static_n"][0] if numbers["mesh_force_quasi_static_n"] else float("nan")
    print(f"{numbers['speed_kmh']:g} km/h over {numbers['travel_m']:.1f} m, gradient under the train {g0:.1f} -> {g1:.1f} per mille")
    print(f"  mesh force, {WINDOW_S:g} s window means: within {numbers['mesh_force_max_abs_deviation_n']:.0f} N of the quasi-static "
          f"balance ({100 * numbers['mesh_force_max_abs_deviation_n'] / q0:.2f} % of its {q0 / 1e3:.1f} kN at the start; "
          f"{100 * numbers['mesh_force_max_rel_deviation']:.2f} % of the window's own value at most, largest where the force is small)")
    print(f"  wheel loads + mesh F_z within {100 * numbers['normal_load_max_rel_deviation']:.2f} % of the quasi-static balance, "
          f"smallest wheel load {numbers['min_wheel_load_n'] / 1e3:.1f} kN")
    print(f"  engagement depth min {numbers['engagement_depth_min_m'] * 1e3:.2f} mm (limit {s['engagement']['limit_m'] * 1e3:.1f} mm), "
          f"climb-out safety min {s['climb_out']['safety_min']:.2f} (limit {s['climb_out']['limit']:.2f}), tooth force "
          f"{s['tooth_force']['max_n'] / 1e3:.1f} kN of {s['tooth_force']['rated_n'] / 1e3:.0f} kN rated")
    print(f"wrote {args.out}")
