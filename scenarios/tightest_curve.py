"""Scenario script: the line's tightest curve at its speed (see tightest_curve.toml).

Run as is: `python scenarios/tightest_curve.py` (4 s recorded). Writes to --out the result file
run_<speed>kmh.h5, report.png (over the distance travelled: Y/Q per wheel, EN 14363 2 m means,
against Nadal's limit; the wheelsets' lateral displacements against the flange clearance and the
pinion's lateral margin on the rack bar; the wheel loads; the mesh force against the quasi-static
balance; the car-body lateral acceleration against v^2 / R - g h / s_0) and numbers.json (every
number below), and prints a summary.

The steady part: the curve's quantities are averaged over the last STEADY_S seconds of the record
(the flange contact and the car body's lateral swing settle within about 1 s of the start; the
record after the run-in is what the safety indices use, as rackfem.analysis.rack_safety).
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np

from _common import HERE, moving_mean, parse, run_validation_speed
from rackfem.analysis.rack_safety import dq_over_q, nadal_limit, nominal_static_wheel_load_n, y_over_q_en14363
from rackfem.gear.strub import StrubGeometry
from rackfem.simulation.alignment_loads import quasi_static_train_forces
from rackfem.track.alignment import cant_deficiency_m, uncompensated_lateral_acceleration_m_per_s2
from rackfem.vehicle.builder import GRAVITY_M_PER_S2 as G

STEADY_S = 0.5  # the steady means: the last 0.5 s of the record (4 m at 30 km/h, whole mesh periods: 20.8 of them)


def curve_row(scenario) -> dict:
    """The scenario's curve segment (the script's scenario has one)."""
    rows = [r for r in scenario.track.alignment if r.get("type") == "curve"]
    if len(rows) != 1:
        raise SystemExit(f"{scenario.file}: expected one [[track.alignment]] curve, found {len(rows)}")
    return rows[0]


def run(toml: Path, out_dir: Path, duration_s: float | None) -> dict:
    scenario, speed, result = run_validation_speed(toml, out_dir, duration_s)
    numbers, series = analyse(scenario, result, speed)
    (out_dir / "numbers.json").write_text(json.dumps(numbers, indent=2))
    plot(out_dir / "report.png", scenario, numbers, series)
    return numbers


def analyse(scenario, result, speed_kmh: float) -> tuple[dict, dict]:
    """The report's numbers and the series of its figure."""
    row = curve_row(scenario)
    radius, cant = float(row["radius_m"]), float(row.get("cant_m", 0.0))
    tr, veh, con, sp = scenario.track, scenario.vehicle, scenario.contact, scenario.safety
    s0, theta = tr.rail_centre_distance_m, tr.gradient_rad
    v = speed_kmh / 3.6
    t = np.asarray(result.time)
    keep = t >= result.attrs["run_in_s"] - 1e-12
    late = t >= t[-1] - STEADY_S
    fs = float(result.sample_rate_hz)
    speed = np.asarray(result["train_speed"])
    travel = np.concatenate([[0.0], np.cumsum(0.5 * (speed[1:] + speed[:-1]) * np.diff(t))])
    y = np.column_stack([result[f"wheel_{k}_lateral_force"] for k in range(1, 9)])
    q = np.column_stack([result[f"wheel_{k}_normal_force"] for k in range(1, 9)])
    yq = y_over_q_en14363(y[keep], q[keep], travel[keep], fs)
    ratio = y[keep] / np.maximum(q[keep], 1.0)
    nadal = nadal_limit(math.radians(con.flange_angle_deg), sp.nadal_friction_coefficient)
    # dQ/Q against the wheel's static load on straight track, M g cos(theta) / 8: the curve's own load transfer
    # (cant excess or deficiency, the flange forces' moment) counts, as in the twist and curve checks
    q0 = nominal_static_wheel_load_n(scenario)
    dq = dq_over_q(q[keep], fs, static_load_n=np.full(8, q0))
    lat = np.array([np.mean(result[f"wheelset_{n}_lateral_displacement"][late]) for n in range(1, 5)])
    yaw = np.array([np.mean(result[f"wheelset_{n}_yaw"][late]) for n in range(1, 5)])
    c = con.flange_clearance_m
    flange = []
    for n in range(1, 5):  # beyond the clearance the flange touches (the rail's lateral give adds to it)
        if abs(lat[n - 1]) >= c:
            wheel = 2 * n - 1 if lat[n - 1] > 0 else 2 * n  # +y: the left wheel's flange on the left rail
            side = "left" if lat[n - 1] > 0 else "right"
            inner = (side == "left") == (radius > 0)
            flange.append({"wheelset": n, "wheel": wheel, "rail": f"{side} ({'inner' if inner else 'outer'})"})
    # the pinion on the rack bar: its lateral offset is its carrier's (vehicle.pinion_mount = wheelset: the pinion
    # on the axle, on the track centre line with the rack at track.rack_lateral_offset_m = 0)
    geometry = StrubGeometry.from_rack_parameters(scenario.rack)
    margin = 0.5 * abs(geometry.pinion_face_width_m - geometry.rack_face_width_m)
    pinion = {"mount": veh.pinion_mount}
    if veh.pinion_mount == "wheelset":
        ws = veh.pinion_wheelset
        off = np.asarray(result[f"wheelset_{ws}_lateral_displacement"])[keep] - tr.rack_lateral_offset_m
        pinion.update({"wheelset": ws, "lateral_offset_mean_m": float(np.mean(off[late[keep]])),
                       "lateral_offset_max_abs_m": float(np.max(np.abs(off))),
                       "full_face_margin_m": margin,
                       "full_face_width_kept": bool(np.max(np.abs(off)) <= margin),
                       "yaw_to_rack_rad": float(yaw[ws - 1]),
                       "tooth_edge_longitudinal_offset_m": float(abs(yaw[ws - 1]) * 0.5 * geometry.contact_face_width_m)})
    qs = quasi_static_train_forces(scenario, t, speed)
    fn = np.asarray(result["pinion_mesh_force"])
    fn_late, fn_qs = float(np.mean(fn[late])), float(np.mean(qs["mesh_normal_force_n"][late]))
    alpha = math.radians(scenario.rack.pressure_angle_deg)
    # Roeckl's empirical curve resistance of metre-gauge stock (textbook form, for information): 400 / (R - 20) N/kN
    roeckl = veh.total_mass_kg * G * 0.4 / (abs(radius) - 20.0) if abs(radius) > 20.0 else math.nan
    # in the canted plane on the incline: v_h^2 / R cos(phi) - g cos(theta) sin(phi) (the recorder's term, alignment_loads)
    sphi = cant / s0
    cphi = math.sqrt(1.0 - sphi * sphi)
    vh = v * math.cos(theta)
    a_q = vh * vh / abs(radius) * cphi - G * math.cos(theta) * sphi
    acc_y = np.asarray(result["carbody_acc_y"])
    safety = json.loads(result.attrs["rack_safety_json"])
    # Newton's law across and normal to the track plane, over the steady window: the rails' lateral force is the car
    # body's mass times its recorded lateral acceleration (the curve's a_q plus its own swing) plus the other
    # bodies' mass times a_q (their own lateral accelerations are small once the flanges hold the wheelsets); the
    # rails' normal force (wheels and mesh F_z) is M (g cos(theta) cos(phi) + v_h^2 kappa sin(phi)) (the
    # car body's vertical motion in the curve is small)
    m_all, m_cb = veh.total_mass_kg, veh.carbody_mass_kg
    sign = 1.0 if radius > 0 else -1.0  # towards the curve centre
    y_sum = float(sign * np.mean(y[late].sum(axis=1)))
    y_expected = float(m_cb * sign * np.mean(np.asarray(result["carbody_acc_y"])[late]) + (m_all - m_cb) * a_q)
    n_sum = float(np.mean(q[late].sum(axis=1) + np.asarray(result["pinion_mesh_force_z"])[late]))
    n_expected = m_all * (G * math.cos(theta) * cphi + vh * vh / abs(radius) * sphi)
    numbers = {
        "speed_kmh": speed_kmh, "radius_m": radius, "cant_m": cant, "gradient_permille": tr.gradient_permille,
        "travel_m": float(travel[-1] - travel[keep][0]), "steady_window_s": STEADY_S,
        "cant_deficiency_m": float(cant_deficiency_m(v, abs(radius), cant, s0, G)),
        "equilibrium_cant_m": float(s0 * v * v / (G * abs(radius))),
        "a_q_small_angle_m_per_s2": float(uncompensated_lateral_acceleration_m_per_s2(v, abs(radius), cant, s0,
                                                                                       gravity_m_per_s2=G)),
        "a_q_canted_plane_m_per_s2": a_q,
        "carbody_acc_y_mean_m_per_s2": float(sign * np.mean(acc_y[late])),
        "mass_kg": m_all, "carbody_mass_kg": m_cb,
        "lateral_wheel_forces_sum_n": y_sum, "lateral_balance_expected_n": y_expected,
        "lateral_balance_rel_deviation": (y_sum - y_expected) / (m_all * a_q) if a_q else None,
        "normal_forces_sum_n": n_sum, "normal_balance_expected_n": n_expected,
        "normal_balance_rel_deviation": n_sum / n_expected - 1.0,
        "y_over_q_2m_max_abs_per_wheel": [float(x) for x in yq["max_abs"]],
        "y_over_q_2m_max_abs": float(yq["max_abs_all"]),
        "y_over_q_instant_max_abs_per_wheel": np.max(np.abs(ratio), axis=0).tolist(),
        "y_over_q_steady_per_wheel": (np.mean(y[late], axis=0) / np.mean(q[late], axis=0)).tolist(),
        "y_over_q_windows": int(yq["centres_m"].size),
        "nadal_limit": nadal, "y_over_q_limit_en14363_r250": sp.y_over_q_limit,
        "static_wheel_load_n": q0,
        "dq_over_q_max_per_wheel": [float(x) for x in dq["max"]], "dq_over_q_max": dq["max_all"],
        "dq_over_q_limit": sp.dq_over_q_limit,
        "wheel_load_steady_n": np.mean(q[late], axis=0).tolist(),
        "wheel_lateral_force_steady_n": np.mean(y[late], axis=0).tolist(),
        "wheelset_lateral_steady_m": lat.tolist(), "wheelset_yaw_steady_rad": yaw.tolist(),
        "flange_clearance_m": c, "flange_contact": flange,
        "pinion": pinion,
        "mesh_force_steady_n": fn_late, "mesh_force_quasi_static_n": fn_qs,
        "mesh_force_minus_quasi_static_n": fn_late - fn_qs,
        "curve_resistance_from_mesh_n": (fn_late - fn_qs) * math.cos(alpha),
        "curve_resistance_roeckl_n": roeckl,
        "rack_safety": safety,
        "wall_time_s": float(result.attrs["wall_time_s"]),
    }
    series = {"d": travel, "keep": keep, "yq_centres": yq["centres_m"], "yq": yq["y_over_q_2m"],
              "lat": np.column_stack([result[f"wheelset_{n}_lateral_displacement"] for n in range(1, 5)]), "q": q,
              "fn": fn, "fn_qs": qs["mesh_normal_force_n"], "acc_y": sign * acc_y, "n_mean": max(1, int(round(0.1 * fs)))}
    return numbers, series


def plot(path: Path, scenario, numbers: dict, s: dict) -> None:
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(9, 12.5), constrained_layout=True)
    FigureCanvasAgg(fig)
    ax = fig.subplots(5, 1, sharex=True)
    d, keep, n = s["d"], s["keep"], s["n_mean"]
    colours = [f"C{i}" for i in range(8)]
    for k in range(8):
        ax[0].plot(s["yq_centres"], s["yq"][:, k], "o-", ms=3, color=colours[k], label=f"wheel {k + 1}")
    ax[0].axhline(numbers["nadal_limit"], color="r", ls="--", lw=1, label=f"Nadal {numbers['nadal_limit']:.2f}")
    ax[0].axhline(-numbers["nadal_limit"], color="r", ls="--", lw=1)
    ax[0].set_ylabel("Y/Q, EN 14363 2 m mean")
    ax[0].legend(fontsize=7, ncol=5)
    c = numbers["flange_clearance_m"] * 1e3
    for w in range(4):
        ax[1].plot(d[keep], s["lat"][keep, w] * 1e3, label=f"wheelset {w + 1}")
    ax[1].axhspan(-c, c, color="0.9", label=f"flange clearance +-{c:g} mm")
    p = numbers["pinion"]
    if "full_face_margin_m" in p:
        m = p["full_face_margin_m"] * 1e3
        ax[1].axhline(m, color="k", ls=":", lw=1, label=f"pinion on wheelset {p['wheelset']}: full 60 mm face kept within +-{m:g} mm")
        ax[1].axhline(-m, color="k", ls=":", lw=1)
    ax[1].set_ylabel("lateral displacement (mm)\n(+: to the curve's left)")
    ax[1].legend(fontsize=7, ncol=2)
    for k in range(8):
        ax[2].plot(d[keep], moving_mean(s["q"][keep, k], n) / 1e3, color=colours[k], label=f"wheel {k + 1}")
    ax[2].axhline(numbers["static_wheel_load_n"] / 1e3, color="k", ls="--", lw=0.8, label="static, straight track")
    ax[2].set_ylabel("wheel load Q (kN)\n0.1 s moving mean")
    ax[2].legend(fontsize=7, ncol=5)
    ax[3].plot(d[keep], s["fn"][keep] / 1e3, lw=0.3, color="0.7", label="normal tooth force")
    ax[3].plot(d[keep], moving_mean(s["fn"][keep], n) / 1e3, label="its 0.1 s moving mean")
    ax[3].plot(d[keep], s["fn_qs"][keep] / 1e3, "--", label="quasi-static (M g sin(theta) + R) / cos(alpha), straight track")
    ax[3].set_ylabel("mesh force (kN)")
    ax[3].legend(fontsize=7)
    ax[4].plot(d[keep], s["acc_y"][keep], lw=0.5, label="car body, towards the centre")
    ax[4].plot(d[keep], moving_mean(s["acc_y"][keep], n), label="its 0.1 s moving mean")
    ax[4].axhline(numbers["a_q_canted_plane_m_per_s2"], color="k", ls="--", lw=0.8,
                  label=f"a_q = v_h^2 cos(phi) / R - g cos(theta) sin(phi) = {numbers['a_q_canted_plane_m_per_s2']:.3f}")
    ax[4].set_ylabel("lateral acc. (m/s^2)")
    ax[4].set_xlabel("distance travelled (m)")
    ax[4].legend(fontsize=7)
    for a in ax:
        a.grid(alpha=0.3)
    fig.suptitle(f"{scenario.name}\ncant deficiency {numbers['cant_deficiency_m'] * 1e3:.0f} mm")
    fig.savefig(path, dpi=110)


if __name__ == "__main__":
    args = parse(__doc__, "rackfem-out/tightest_curve", workers=False, raw=True)
    nb = run(HERE / "tightest_curve.toml", Path(args.out), args.duration)
    s = nb["rack_safety"]
    print(f"R = {nb['radius_m']:g} m, cant {nb['cant_m'] * 1e3:g} mm, {nb['gradient_permille']:g} per mille, "
          f"{nb['speed_kmh']:g} km/h: cant deficiency {nb['cant_deficiency_m'] * 1e3:.0f} mm, a_q {nb['a_q_canted_plane_m_per_s2']:.3f} "
          f"m/s^2, car body {nb['carbody_acc_y_mean_m_per_s2']:.3f} m/s^2")
    print(f"  Y/Q (2 m) max {nb['y_over_q_2m_max_abs']:.2f} (wheel {int(np.argmax(nb['y_over_q_2m_max_abs_per_wheel'])) + 1}), "
          f"Nadal {nb['nadal_limit']:.2f}; dQ/Q max {nb['dq_over_q_max']:.2f} (limit {nb['dq_over_q_limit']:g})")
    print("  flange contact: " + (", ".join(f"wheel {f['wheel']} on the {f['rail']} rail" for f in nb["flange_contact"]) or "none")
          + "; wheelsets lateral " + ", ".join(f"{1e3 * y:.1f}" for y in nb["wheelset_lateral_steady_m"]) + " mm, yaw "
          + ", ".join(f"{1e3 * y:.1f}" for y in nb["wheelset_yaw_steady_rad"]) + " mrad")
    p = nb["pinion"]
    if "lateral_offset_max_abs_m" in p:
        print(f"  pinion off the rack centre line: {1e3 * p['lateral_offset_mean_m']:.1f} mm (max {1e3 * p['lateral_offset_max_abs_m']:.1f} mm; "
              f"full face within {1e3 * p['full_face_margin_m']:g} mm), yaw {1e3 * p['yaw_to_rack_rad']:.1f} mrad")
    print(f"  mesh force {nb['mesh_force_steady_n'] / 1e3:.2f} kN, quasi-static (straight) {nb['mesh_force_quasi_static_n'] / 1e3:.2f} kN: "
          f"curve resistance {nb['curve_resistance_from_mesh_n'] / 1e3:.2f} kN (Roeckl {nb['curve_resistance_roeckl_n'] / 1e3:.2f} kN)")
    print(f"  climb-out safety min {s['climb_out']['safety_min']:.2f} (limit {s['climb_out']['limit']:.2f}), tooth force "
          f"{s['tooth_force']['max_n'] / 1e3:.1f} kN of {s['tooth_force']['rated_n'] / 1e3:.0f} kN rated")
    print(f"wrote {args.out}")
