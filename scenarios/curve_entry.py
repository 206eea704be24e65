"""Scenario script: the entry into the line's tightest curve through a transition (see curve_entry.toml).

Run as is: `python scenarios/curve_entry.py` (8 s recorded, about 1 min of wall). Writes to --out the result file run_30kmh.h5,
report.png (over the distance travelled: the curvature and cant under the front and rear wheelsets; Y/Q per
wheel, EN 14363 2 m means, against Nadal's limit; dQ/Q per wheel against the static load; the wheelsets'
lateral displacements against the flange clearance; the car-body lateral acceleration against a_q at its
chainage) and numbers.json, and prints a summary.

numbers.json also holds Newton's law across the track along the whole entry: the sum of the lateral wheel forces
against the car body's mass times its recorded lateral acceleration plus the other bodies' masses times a_q at
their own chainages and their own lateral accelerations (the wheelsets' from their recorded displacements, a
bogie's the mean of its wheelsets'), as 0.1 s means relative to the largest M |a_q|.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np

from _common import HERE, moving_mean, parse, run_validation_speed
from rackfem.analysis.rack_safety import dq_over_q, nadal_limit, nominal_static_wheel_load_n, y_over_q_en14363
from rackfem.simulation.alignment_loads import profile_loads_for
from rackfem.track.alignment import alignment_from_scenario
from rackfem.vehicle.topology import VehicleTopology


def run(toml: Path, out_dir: Path, duration_s: float | None) -> dict:
    scenario, speed, result = run_validation_speed(toml, out_dir, duration_s)
    numbers, series = analyse(scenario, result, speed)
    (out_dir / "numbers.json").write_text(json.dumps(numbers, indent=2))
    plot(out_dir / "report.png", scenario, numbers, series)
    return numbers


def analyse(scenario, result, speed_kmh: float) -> tuple[dict, dict]:
    """The report's numbers and the series of its figure."""
    topo = VehicleTopology.from_scenario(scenario)
    ref = topo.positions_m()
    al = alignment_from_scenario(scenario, scenario.file)
    t = np.asarray(result.time)
    dt = float(t[1] - t[0])
    keep = t >= result.attrs["run_in_s"] - 1e-12
    fs = float(result.sample_rate_hz)
    speed = np.asarray(result["train_speed"])
    travel = np.concatenate([[0.0], np.cumsum(0.5 * (speed[1:] + speed[:-1]) * np.diff(t))])
    x = ref[:, 0][None, :] + travel[:, None]
    loads = profile_loads_for(scenario, topo, float(np.max(x)) + 20.0)
    s_body = loads.chainage_m(x)
    y = np.column_stack([result[f"wheel_{k}_lateral_force"] for k in range(1, 9)])
    q = np.column_stack([result[f"wheel_{k}_normal_force"] for k in range(1, 9)])
    yq = y_over_q_en14363(y[keep], q[keep], travel[keep], fs)
    con, sp = scenario.contact, scenario.safety
    q0 = nominal_static_wheel_load_n(scenario)
    dq = dq_over_q(q[keep], fs, static_load_n=np.full(8, q0))
    nadal = nadal_limit(math.radians(con.flange_angle_deg), sp.nadal_friction_coefficient)
    lat = np.column_stack([result[f"wheelset_{n}_lateral_displacement"] for n in range(1, 5)])
    # Newton's law across the track (module docstring)
    m = np.array([b.mass_kg for b in topo.bodies])
    cb = topo.carbody_row
    a_q = loads.lateral_acceleration_m_per_s2(x, np.repeat(speed[:, None], len(m), axis=1))
    own = np.zeros(x.shape)
    for n_ws, row in enumerate(topo.wheelset_rows, start=1):
        own[:, row] = np.gradient(np.gradient(lat[:, n_ws - 1], dt), dt)
    for bogie in {ln.upper for ln in topo.links_of("primary")}:
        own[:, bogie] = np.mean([own[:, ln.lower] for ln in topo.links_of("primary") if ln.upper == bogie], axis=0)
    for p in topo.pinions:
        own[:, p.body] = own[:, p.carrier]
    others = np.arange(len(m)) != cb
    expected = m[cb] * np.asarray(result["carbody_acc_y"]) + ((a_q + own)[:, others] * m[others]).sum(axis=1)
    n = max(1, int(round(0.1 / dt)))
    dev = np.convolve((y.sum(axis=1) - expected)[keep], np.ones(n) / n, mode="valid")
    scale = m.sum() * float(np.max(np.abs(a_q[keep])))
    ws = topo.wheelset_rows
    cant_ws = al.cant_m(s_body[:, ws])
    twist_wheelbase = np.abs(cant_ws[:, 0] - cant_ws[:, 1])  # front bogie: the cross-level difference of its wheelsets
    safety = json.loads(result.attrs["rack_safety_json"])
    curve = next(r for r in scenario.track.alignment if r.get("type") == "curve")  # the curve it enters
    numbers = {
        "speed_kmh": speed_kmh,
        "radius_m": float(curve["radius_m"]), "cant_m": float(curve.get("cant_m", 0.0)),
        "travel_m": float(travel[-1] - travel[keep][0]),
        "rear_wheelset_chainage_end_m": float(s_body[-1, ws[-1]]),
        "twist_front_bogie_max_m": float(np.max(twist_wheelbase)),
        "y_over_q_2m_max_abs_per_wheel": [float(v) for v in yq["max_abs"]],
        "y_over_q_2m_max_abs": float(yq["max_abs_all"]), "nadal_limit": nadal,
        "static_wheel_load_n": q0,
        "dq_over_q_max_per_wheel": [float(v) for v in dq["max"]], "dq_over_q_max": dq["max_all"],
        "dq_over_q_limit": sp.dq_over_q_limit,
        "wheelset_lateral_min_m": np.min(lat[keep], axis=0).tolist(), "wheelset_lateral_max_m": np.max(lat[keep], axis=0).tolist(),
        "flange_clearance_m": con.flange_clearance_m,
        "carbody_acc_y_end_m_per_s2": float(np.mean(np.asarray(result["carbody_acc_y"])[-n:])),
        "a_q_carbody_end_m_per_s2": float(np.mean(a_q[-n:, cb])),
        "lateral_balance_max_rel_deviation": float(np.max(np.abs(dev)) / scale) if scale > 0 else None,
        "lateral_balance_scale_n": scale,
        "climb_out_safety_min": safety["climb_out"]["safety_min"],
        "tooth_force_max_n": safety["tooth_force"]["max_n"],
        "wall_time_s": float(result.attrs["wall_time_s"]),
    }
    series = {"d": travel, "keep": keep, "yq_centres": yq["centres_m"], "yq": yq["y_over_q_2m"], "dq": dq["dq_over_q"],
              "lat": lat, "acc_y": np.asarray(result["carbody_acc_y"]), "a_q_cb": a_q[:, cb],
              "kappa_front": al.curvature_per_m(s_body[:, ws[0]]), "kappa_rear": al.curvature_per_m(s_body[:, ws[-1]]),
              "cant_front": cant_ws[:, 0], "cant_rear": cant_ws[:, -1], "n_mean": n}
    return numbers, series


def plot(path: Path, scenario, numbers: dict, s: dict) -> None:
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(9, 12.5), constrained_layout=True)
    FigureCanvasAgg(fig)
    ax = fig.subplots(5, 1, sharex=True)
    d, keep = s["d"], s["keep"]
    ax[0].plot(d, 1e3 * s["kappa_front"], label="curvature at the front wheelset (1/km)")
    ax[0].plot(d, 1e3 * s["kappa_rear"], "--", label="at the rear wheelset")
    ax[0].plot(d, 1e3 * s["cant_front"] / 2.5, label="cant at the front wheelset (mm / 2.5)")
    ax[0].plot(d, 1e3 * s["cant_rear"] / 2.5, "--", label="at the rear wheelset")
    ax[0].set_ylabel("alignment")
    ax[0].legend(fontsize=7, ncol=2)
    for k in range(8):
        ax[1].plot(s["yq_centres"], s["yq"][:, k], "o-", ms=2, color=f"C{k}", label=f"wheel {k + 1}")
    for sign in (1, -1):
        ax[1].axhline(sign * numbers["nadal_limit"], color="r", ls="--", lw=1)
    ax[1].set_ylabel(f"Y/Q, EN 14363 2 m mean\n(Nadal {numbers['nadal_limit']:.2f} dashed)")
    ax[1].legend(fontsize=7, ncol=4)
    for k in range(8):
        ax[2].plot(d[keep], s["dq"][:, k], color=f"C{k}", label=f"wheel {k + 1}")
    ax[2].axhline(numbers["dq_over_q_limit"], color="r", ls="--", lw=1, label=f"limit {numbers['dq_over_q_limit']:g}")
    ax[2].set_ylabel("dQ/Q against the static load\n(20 Hz low-pass)")
    ax[2].legend(fontsize=7, ncol=5)
    c = numbers["flange_clearance_m"] * 1e3
    for w in range(4):
        ax[3].plot(d[keep], s["lat"][keep, w] * 1e3, label=f"wheelset {w + 1}")
    ax[3].axhspan(-c, c, color="0.9", label=f"flange clearance +-{c:g} mm")
    ax[3].set_ylabel("lateral displacement (mm)\n(+: to the curve's left)")
    ax[3].legend(fontsize=7, ncol=3)
    ax[4].plot(d[keep], moving_mean(s["acc_y"][keep], s["n_mean"]), label="car body (0.1 s moving mean)")
    ax[4].plot(d[keep], s["a_q_cb"][keep], "k--", lw=0.8, label="a_q at the car body's chainage")
    ax[4].set_ylabel("lateral acc. (m/s^2)")
    ax[4].set_xlabel("distance travelled (m)")
    ax[4].legend(fontsize=7)
    for a in ax:
        a.grid(alpha=0.3)
    fig.suptitle(scenario.name)
    fig.savefig(path, dpi=110)


if __name__ == "__main__":
    args = parse(__doc__, "rackfem-out/curve_entry", workers=False, raw=True)
    nb = run(HERE / "curve_entry.toml", Path(args.out), args.duration)
    print(f"{nb['speed_kmh']:g} km/h over {nb['travel_m']:.1f} m towards R = {nb['radius_m']:.0f} m, cant {1e3 * nb['cant_m']:.0f} mm "
          f"(rear wheelset at chainage {nb['rear_wheelset_chainage_end_m']:.1f} m); twist over the front bogie "
          f"{1e3 * nb['twist_front_bogie_max_m']:.1f} mm")
    print(f"  Y/Q (2 m) max {nb['y_over_q_2m_max_abs']:.2f} (wheel {int(np.argmax(nb['y_over_q_2m_max_abs_per_wheel'])) + 1}), "
          f"Nadal {nb['nadal_limit']:.2f}; dQ/Q max {nb['dq_over_q_max']:.2f} (wheel {int(np.argmax(nb['dq_over_q_max_per_wheel'])) + 1}, "
          f"limit {nb['dq_over_q_limit']:g})")
    print(f"  car body lateral acc. at the end {nb['carbody_acc_y_end_m_per_s2']:.3f} m/s^2, a_q {nb['a_q_carbody_end_m_per_s2']:.3f}; "
          f"lateral balance within {100 * nb['lateral_balance_max_rel_deviation']:.1f} % of M |a_q|")
    print(f"  climb-out safety min {nb['climb_out_safety_min']:.2f}, tooth force max {nb['tooth_force_max_n'] / 1e3:.1f} kN")
    print(f"wrote {args.out}")
