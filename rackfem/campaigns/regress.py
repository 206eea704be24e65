"""Headless regression simulations: short reference runs whose key scalars are stored with tolerances.

Each :class:`RegressionCase` is a short two-stage run of the default scenario or of a scenario file
of ``scenarios/``, with overrides. A ``steady`` case stores its key scalars
(:func:`rackfem.campaigns.sweep.key_scalars`) and the car-body bounce and pitch eigenfrequencies of
the vehicle (:func:`vehicle_eigenfrequencies`); a ``braking`` case the quantities of
:func:`braking_quantities`, a ``gradient`` case those of :func:`gradient_quantities`, a ``curve`` case those of
:func:`curve_quantities`, a ``curve_entry`` case those of :func:`curve_entry_quantities`. They are
stored in ``tests/regression/<case>.json`` with a tolerance per quantity and the reason for it.
:func:`run_regression` computes the cases afresh and compares (``rackfem regress``), or rewrites
the references (``rackfem regress --update --reason "..."``).

Tolerances
----------
The simulation is deterministic on one machine: the same build of Exudyn, numpy and the BLAS
gives bit-identical signals (the Dask test checks this exactly; halving the Newton tolerance,
1e-4 -> 5e-5, also gives bit-identical results, so the Newton iteration counts are not close to
their stopping threshold). Across machines the round-off differs (the order of floating-point sums
in Eigen's sparse LU and in numpy's BLAS, FMA and SIMD use, libm). Measured sensitivity: a
relative perturbation of 1e-10 of the car-body mass moves every quantity by at most 3e-8
relative (an amplification below 300 over the 0.7 s run, no chaotic growth), so round-off
differences of 1e-16 per operation should stay far below 1e-8. A real model change is much
larger: +1 % car-body mass moves the mean loads by 7e-3, the RMS fluctuations by 7e-3, the
car-body level by 0.03-0.06 dB and the bounce frequency by 5e-3. The tolerances of
:data:`TOLERANCES` sit between the two, at least 1e3 above the perturbation response and below
the response to a 1 % mass change. Cross-machine differences were not measured (one machine);
widen a tolerance only with the measured difference in the commit that does it. The braking and
gradient cases (:data:`BRAKING_TOLERANCES`, :data:`GRADIENT_TOLERANCES`) were set the same way, from
the same two perturbations of their own runs (the measured responses are in each reason), as were the
rack-entry, curve and curve-entry cases' (:data:`RACK_ENTRY_TOLERANCES`, :data:`CURVE_TOLERANCES`,
:data:`CURVE_ENTRY_TOLERANCES`).
"""

from __future__ import annotations

import contextlib
import dataclasses
import datetime as _dt
import io
import json
import logging
import math
import os
import platform
import tempfile
from pathlib import Path

import numpy as np

from rackfem import __version__
from rackfem._io import atomic_write_json
from rackfem.errors import RackfemUserError
from rackfem.scenario import Scenario, apply_overrides, default_scenario, scenario_to_toml

log = logging.getLogger(__name__)

SHORT = {"solver": {"equilibrium_duration_s": 0.3, "run_in_s": 0.1}}
#: SHORT with a fixed run-in (no extension while the pitch rate settles): the brake acts from its end
SHORT_FIXED = {"solver": {"equilibrium_duration_s": 0.3, "run_in_s": 0.1, "run_in_max_s": 0.1}}


@dataclasses.dataclass(frozen=True)
class RegressionCase:
    """One reference run: the default scenario (or ``scenario_file``) with ``overrides``, at ``speed_kmh`` for ``duration_s``.

    Attributes
    ----------
    name
        File stem of the reference, ``tests/regression/<name>.json``.
    speed_kmh, duration_s
        Running speed and recorded seconds (after ``solver.run_in_s``).
    overrides
        ``{section: {key: value}}`` applied to the default scenario.
    description
        What the case exercises.
    scenario_file
        Base scenario, a path relative to the source tree (``scenarios/...toml``); empty: the default scenario.
    kind
        Which quantities are stored: ``steady`` (key scalars and eigenfrequencies), ``braking``
        (:func:`braking_quantities`), ``gradient`` (:func:`gradient_quantities`), ``rack_entry``
        (:func:`rack_entry_quantities`), ``curve`` (:func:`curve_quantities`) or ``curve_entry``
        (:func:`curve_entry_quantities`).
    """

    name: str
    speed_kmh: float
    duration_s: float
    overrides: dict
    description: str = ""
    scenario_file: str = ""
    kind: str = "steady"

    def scenario(self) -> Scenario:
        """The resolved scenario of the case.

        Raises
        ------
        RackfemUserError
            The scenario file is not there (an installation without the source tree).
        """
        if not self.scenario_file:
            return apply_overrides(default_scenario(), self.overrides, "override")
        from rackfem.scenario import load_scenario

        path = Path(__file__).resolve().parents[2] / self.scenario_file
        if not path.is_file():
            raise RackfemUserError(f"regression case '{self.name}' runs {self.scenario_file} of the rackfem source tree, "
                                   "which this installation does not have")
        return apply_overrides(load_scenario(path), self.overrides, "override")

    def as_dict(self) -> dict:
        """The definition, as stored beside the reference values (the base scenario and kind only when not the default)."""
        out = {"speed_kmh": self.speed_kmh, "duration_s": self.duration_s, "overrides": self.overrides,
               "description": self.description}
        if self.scenario_file:
            out["scenario_file"] = self.scenario_file
        if self.kind != "steady":
            out["kind"] = self.kind
        return out

    def tolerances(self) -> dict[str, tuple[float, float, str]]:
        """Quantity -> (rtol, atol, why) of the case's kind."""
        return {"steady": TOLERANCES, "braking": BRAKING_TOLERANCES, "gradient": GRADIENT_TOLERANCES,
                "rack_entry": RACK_ENTRY_TOLERANCES, "curve": CURVE_TOLERANCES,
                "curve_entry": CURVE_ENTRY_TOLERANCES}[self.kind]


#: the reference runs (the steady ones about 0.7 s simulated, 10-15 s wall each; the scenario ones 2.4, 3.1, 1.9 and 2.5 s
#: simulated, 20-40 s wall each on a loaded 2-core machine; curve_entry 5.7 s simulated at h = 5e-5 s, 51 s wall alone at load 1.3)
CASES: tuple[RegressionCase, ...] = (
    RegressionCase("rigid_20kmh", 20.0, 0.3, SHORT, "rigid car on the 120 per mille FE track at the rated speed 20 km/h"),
    RegressionCase("rigid_30kmh", 30.0, 0.3, SHORT, "rigid car on the 120 per mille FE track at the limit speed 30 km/h"),
    RegressionCase("flexible_30kmh", 30.0, 0.3, {**SHORT, "flex": {"wheelsets": "flexible"}},
                   "four flexible (modal, coarse mesh) wheelsets at the limit speed 30 km/h"),
    RegressionCase("brake_downhill", 30.0, 2.7, {**SHORT_FIXED, "drive": {"emergency_brake_start_s": 0.1}},
                   "emergency brake downhill at 30 km/h on 120 per mille (excited track), triggered at the end of the "
                   "0.1 s run-in: the 1.5 s ramp to 35 kN m and 1.2 s at the full brake force",
                   scenario_file="scenarios/emergency_brake_downhill.toml", kind="braking"),
    RegressionCase("gradient_transition", 20.0, 2.0, SHORT_FIXED,
                   "120 per mille to level through the R_v = 500 m crest at 20 km/h (smooth track): the front bogie "
                   "and the pinion run 11 m into the crest",
                   scenario_file="scenarios/gradient_transition.toml", kind="gradient"),
    RegressionCase("rack_entry", 10.0, 1.8, SHORT_FIXED,
                   "rack entry from adhesion at 10 km/h (smooth track): the tooth rides onto a tooth top of the sprung entry "
                   "piece, slides 1.9 m over it at 2 % overspeed, drops into a gap and hits the flank; 0.25 s after the drop",
                   scenario_file="scenarios/rack_entry.toml", kind="rack_entry"),
    RegressionCase("tightest_curve", 30.0, 1.5, SHORT_FIXED,
                   "the line's tightest curve at the limit speed (scenarios/tightest_curve.toml, smooth track): steady "
                   "curving with flange contact on the 120 per mille climb",
                   scenario_file="scenarios/tightest_curve.toml", kind="curve"),
    RegressionCase("curve_entry", 30.0, 5.6, SHORT_FIXED,
                   "the line's tightest curve, R = 60 m with 55 mm cant, entered from the straight through the 35 m transition "
                   "at the limit speed (scenarios/curve_entry.toml, smooth track): the front bogie through the transition "
                   "(twist, flange contact) and 4.5 m into the curve",
                   scenario_file="scenarios/curve_entry.toml", kind="curve_entry"),
)

#: quantity -> (rtol, atol, why); a value passes if |value - reference| <= atol + rtol |reference|
TOLERANCES: dict[str, tuple[float, float, str]] = {
    "wheel_load_mean_n": (1e-4, 0.0, "static load path M g cos(theta) / 8; 1e-10 perturbation -> 7e-11, "
                                     "+1 % car-body mass -> 7e-3"),
    "wheel_load_rms_dynamic_n": (1e-3, 0.0, "wheel-load fluctuation; 1e-10 perturbation -> 3e-8, +1 % car-body mass -> 7e-3"),
    "mesh_force_mean_n": (1e-4, 0.0, "M g sin(theta) / cos(alpha) plus running resistance; 1e-10 perturbation -> 3e-9, "
                                     "+1 % car-body mass -> 7e-3"),
    "mesh_force_rms_dynamic_n": (1e-3, 0.0, "tooth-mesh fluctuation with backlash; 1e-10 perturbation -> 1e-8, "
                                            "+1 % car-body mass -> 7e-3"),
    "mesh_force_peak_frequency_hz": (0.0, 0.5, "the mesh frequency v / pitch, on the 0.42 Hz grid of the 8x zero-padded "
                                               "spectrum of 0.3 s: at most one grid step"),
    "carbody_acc_z_level_db": (0.0, 0.01, "0.01 dB is 0.1 % in RMS acceleration; 1e-10 perturbation -> 1e-8 dB, "
                                          "+1 % car-body mass -> 0.03-0.06 dB"),
    "carbody_bounce_hz": (1e-6, 0.0, "linear eigenproblem of the vehicle (wheelsets clamped): LAPACK round-off only; "
                                     "+1 % car-body mass -> 5e-3"),
    "carbody_pitch_hz": (1e-6, 0.0, "linear eigenproblem of the vehicle (wheelsets clamped): LAPACK round-off only; "
                                    "+1 % car-body mass -> 1.3e-4"),
}

#: the braking case's quantities (:func:`braking_quantities`): quantity -> (rtol, atol, why); measured responses
#: relative to the value, for a 1e-10 relative perturbation of the car-body mass and for +1 % car-body mass
BRAKING_TOLERANCES: dict[str, tuple[float, float, str]] = {
    "deceleration_m_per_s2": (1e-4, 0.0, "(F_b + G + R) / M_eff, straight-line fit over 0.6 s; 1e-10 perturbation -> 1.4e-10, "
                                         "+1 % car-body mass -> 1.4e-2"),
    "distance_at_end_m": (1e-4, 0.0, "travel from the trigger (20 m); 1e-10 perturbation -> 1.2e-11, +1 % car-body mass -> 1.4e-3"),
    "speed_at_end_m_per_s": (1e-4, 0.0, "speed 2.7 s after the trigger; 1e-10 perturbation -> 4.2e-11, "
                                        "+1 % car-body mass -> 4.5e-3"),
    "mesh_force_mean_constant_phase_n": (1e-4, 0.0, "braking tooth force |(M + 4 I_w / r_w^2) a_1 + G + R| / cos(alpha); "
                                                    "1e-10 perturbation -> 5e-12, +1 % car-body mass -> 5.8e-4"),
    "mesh_force_peak_n": (1e-4, 0.0, "largest normal tooth force (one sample, the excited track's dynamic peak); 1e-10 "
                                     "perturbation -> 5.7e-9, +1 % car-body mass -> 9.4e-4"),
    "tooth_force_utilisation": (1e-4, 0.0, "the peak over the rated 150 kN; 1e-10 perturbation -> 5.7e-9, "
                                           "+1 % car-body mass -> 9.4e-4"),
}

#: the gradient case's quantities (:func:`gradient_quantities`), with the responses measured as for the braking case
GRADIENT_TOLERANCES: dict[str, tuple[float, float, str]] = {
    "mesh_force_mean_n": (1e-4, 0.0, "sum m g sin(theta) / cos(alpha) at the bodies' chainages plus running resistance; "
                                     "1e-10 perturbation -> 7e-11, +1 % car-body mass -> 7.3e-3"),
    "wheel_load_mean_n": (1e-4, 0.0, "sum m g cos(theta) / 8 at the bodies' chainages; 1e-10 perturbation -> 7e-11, "
                                     "+1 % car-body mass -> 7.2e-3"),
    "climb_out_safety_min": (1e-5, 0.0, "hold-down over lifting force, both scale with the load; 1e-10 perturbation -> "
                                        "6e-11, +1 % car-body mass -> 1.5e-4"),
    "engagement_depth_min_m": (0.0, 1e-11, "working depth 44.56 mm minus the pinion lift (-40 um): the mass barely moves it; "
                                           "1e-10 perturbation -> 7e-15 m, +1 % car-body mass -> 9.4e-11 m"),
}

#: the rack-entry case's quantities (:func:`rack_entry_quantities`), with the responses measured as for the braking case
RACK_ENTRY_TOLERANCES: dict[str, tuple[float, float, str]] = {
    "peak_tooth_force_n": (1e-4, 0.0, "flank impact as the entry piece springs back under the tooth (step rate); 1e-10 "
                                      "perturbation -> 1.8e-10, +1 % car-body mass -> 2.6e-3"),
    "max_top_force_n": (1e-5, 0.0, "tooth-top force, F_0 + k h_w of the piece's springs plus the sliding's dynamics; 1e-10 "
                                   "perturbation -> 3.0e-9, +1 % car-body mass -> 5.6e-4"),
    "max_piece_deflection_m": (0.0, 1e-10, "the piece pushed down by the working depth less the top contact's compression; "
                                           "1e-10 perturbation -> 3.5e-14 m, +1 % car-body mass -> 3.2e-6 m"),
    "engagement_time_s": (0.0, 5e-5, "arrival plus the drift of the tooth phase to a gap at the overspeed (kinematic), on the "
                                     "1e-4 s step grid; unchanged by both perturbations (1e-10 and +1 % car-body mass)"),
    "adhesion_traction_n": (1e-4, 0.0, "mean adhesion torque / r_w before the arrival: G + R; 1e-10 perturbation -> 7.2e-11, "
                                       "+1 % car-body mass -> 7.2e-3"),
}

#: the curve case's quantities (:func:`curve_quantities`), with the responses measured as for the braking case
CURVE_TOLERANCES: dict[str, tuple[float, float, str]] = {
    "mesh_force_mean_n": (1e-4, 0.0, "M g sin(theta) / cos(alpha) plus running resistance; 1e-10 perturbation -> 6.8e-11, "
                                     "+1 % car-body mass -> 7.1e-3"),
    "y_over_q_2m_max": (1e-4, 0.0, "the flanging wheel's largest EN 14363 2 m mean; 1e-10 perturbation -> 2.3e-11, "
                                   "+1 % car-body mass -> 2.4e-3"),
    "wheelset_1_lateral_m": (1e-4, 0.0, "the leading wheelset against its flange, mean of the last 0.5 s; 1e-10 "
                                        "perturbation -> 5.0e-12, +1 % car-body mass -> 5.9e-4"),
    "wheelset_1_yaw_rad": (5e-5, 0.0, "the leading wheelset's angle of attack, mean of the last 0.5 s; 1e-10 perturbation "
                                      "-> 1.6e-12, +1 % car-body mass -> 2.2e-4"),
    "carbody_acc_y_mean_m_per_s2": (1e-4, 0.0, "the curve's a_q plus the car body's lateral swing, mean of the last 0.5 s; "
                                                "1e-10 perturbation -> 2.9e-11, +1 % car-body mass -> 9.0e-4"),
    "climb_out_safety_min": (1e-5, 0.0, "hold-down over lifting force of the pinion; 1e-10 perturbation -> 2.1e-11, "
                                        "+1 % car-body mass -> 1.3e-3"),
}

#: the curve-entry case's quantities (:func:`curve_entry_quantities`), with the responses measured as for the braking case
CURVE_ENTRY_TOLERANCES: dict[str, tuple[float, float, str]] = {
    "mesh_force_mean_n": (1e-4, 0.0, "M g sin(theta) / cos(alpha) plus running and curve resistance; 1e-10 perturbation "
                                     "-> 7.1e-11, +1 % car-body mass -> 7.1e-3"),
    "y_over_q_2m_max": (1e-4, 0.0, "the largest EN 14363 2 m mean: wheel 3 (the pinion's wheelset), still rising in the "
                                   "last window, 3.3 m into the curve; 1e-10 perturbation -> 2.6e-11, "
                                   "+1 % car-body mass -> 2.4e-3"),
    "dq_over_q_max": (1e-4, 0.0, "wheel 1 (leading, inner) unloaded by the twist and the curving, 20 Hz, against "
                                 "M g cos(theta) / 8, the filter's end periods left out; 1e-10 perturbation -> 2.8e-12, "
                                 "+1 % car-body mass -> 2.0e-3"),
    "wheelset_1_lateral_m": (1e-5, 0.0, "the leading wheelset against the outer flange, mean of the last 0.5 s; 1e-10 "
                                        "perturbation -> 5.1e-12, +1 % car-body mass -> 5.5e-4"),
    "wheelset_1_yaw_rad": (1e-5, 0.0, "the leading wheelset's angle of attack, mean of the last 0.5 s; 1e-10 perturbation "
                                      "-> 1.7e-12, +1 % car-body mass -> 1.9e-4"),
    "carbody_acc_y_mean_m_per_s2": (1e-6, 0.0, "a_q at the car body's chainage near the transition's end plus its lateral "
                                                "swing, mean of the last 0.5 s (the mass barely moves it); 1e-10 perturbation "
                                                "-> 5.9e-12, +1 % car-body mass -> 2.1e-5"),
    "climb_out_safety_min": (1e-5, 0.0, "hold-down over lifting force of the pinion, the smallest over the mesh cycle; "
                                        "1e-10 perturbation -> 2.1e-11, +1 % car-body mass -> 9.8e-5"),
}

UNITS: dict[str, str] = {"carbody_bounce_hz": "Hz", "carbody_pitch_hz": "Hz", "deceleration_m_per_s2": "m/s^2",
                         "distance_at_end_m": "m", "speed_at_end_m_per_s": "m/s", "mesh_force_mean_constant_phase_n": "N",
                         "mesh_force_peak_n": "N", "tooth_force_utilisation": "1", "climb_out_safety_min": "1",
                         "engagement_depth_min_m": "m", "peak_tooth_force_n": "N", "max_top_force_n": "N",
                         "max_piece_deflection_m": "m", "engagement_time_s": "s", "adhesion_traction_n": "N", "y_over_q_2m_max": "1", "wheelset_1_lateral_m": "m",
                         "wheelset_1_yaw_rad": "rad", "carbody_acc_y_mean_m_per_s2": "m/s^2", "dq_over_q_max": "1"}


def reference_dir() -> Path:
    """``tests/regression`` of the source tree this package lives in.

    Raises
    ------
    RackfemUserError
        The package is installed without its source tree (pass ``--dir``).
    """
    path = Path(__file__).resolve().parents[2] / "tests" / "regression"
    if not path.parent.is_dir():
        raise RackfemUserError("the regression references live in tests/regression of the rackfem source tree, "
                               "which this installation does not have: pass --dir")
    return path


def vehicle_eigenfrequencies(scenario: Scenario) -> dict[str, float]:
    """Car-body bounce and pitch eigenfrequencies of the vehicle with its wheelsets clamped.

    The vehicle of :func:`rackfem.vehicle.builder.add_vehicle` (car body, bogies, wheelsets,
    pinion, primary and secondary suspensions, links) is built alone in Exudyn, its four
    wheelsets fixed to the ground, and linearised at the reference configuration. The bounce
    (pitch) mode is the undamped mode with the largest share of its kinetic energy in the car-body
    vertical translation (rotation about the lateral axis), :func:`rackfem.vehicle.modes.modal_energy_shares`.

    Returns
    -------
    dict
        ``carbody_bounce_hz``, ``carbody_pitch_hz``.
    """
    import exudyn as exu

    from rackfem.vehicle.builder import add_vehicle
    from rackfem.vehicle.layout import VehicleLayout
    from rackfem.vehicle.modes import modal_energy_shares

    sc = exu.SystemContainer()
    mbs = sc.AddSystem()
    layout = VehicleLayout.from_scenario(scenario)
    with contextlib.redirect_stdout(io.StringIO()):  # Exudyn prints inertia-tensor warnings for the wheelsets
        vehicle = add_vehicle(mbs, scenario, layout)
        ground = mbs.CreateGround()
        for i in range(4):
            mbs.CreateGenericJoint(itemNumbers=[ground, vehicle.bodies[3 + i]], position=list(layout.wheelset_positions[i]),
                                   constrainedAxes=[1] * 6, useGlobalFrame=True, show=False)
        mbs.Assemble()
    vehicle.resolve_indices(mbs)
    freq, share = modal_energy_shares(mbs, vehicle, scenario)
    elastic = freq > 1e-3
    c0 = vehicle.ode2_index[0]
    out = {}
    for name, dof in (("carbody_bounce_hz", c0 + 2), ("carbody_pitch_hz", c0 + 4)):
        k = int(np.argmax(np.where(elastic, share[dof], -1.0)))
        out[name] = float(freq[k])
    return out


def braking_quantities(result, scenario: Scenario) -> dict[str, float]:
    """The quantities of a braking case (the record must reach 0.5 s of constant deceleration, no stop).

    ``deceleration_m_per_s2`` and ``mesh_force_mean_constant_phase_n``: the straight-line fit of the
    car-body speed and the mean normal tooth force over the constant phase of
    :func:`rackfem.simulation.drive.measure_braking` (from the end of the ramp plus 0.3 s to 0.3 s
    before the record's end); ``distance_at_end_m`` and ``speed_at_end_m_per_s``: the travel from the
    trigger and the speed at the record's end; ``mesh_force_peak_n``: the largest normal tooth force
    after the run-in; ``tooth_force_utilisation``: that peak over the rack's rated normal tooth force
    (``rack_safety_json``, :mod:`rackfem.analysis.rack_safety`).

    Raises
    ------
    RuntimeError
        The brake was not applied, or the record is too short for a constant phase.
    """
    from rackfem.simulation.drive import measure_braking

    a = result.attrs
    if not a.get("emergency_brake_applied"):
        raise RuntimeError("braking regression case: the emergency brake was not applied in the record")
    m = measure_braking(result.time, result["train_speed"], result["travelled_distance"], result["pinion_mesh_force"],
                        float(a["emergency_brake_time_s"]), scenario.drive.emergency_brake_ramp_s)
    if "deceleration_m_per_s2" not in m:
        raise RuntimeError("braking regression case: under 0.5 s of constant deceleration in the record")
    tooth = json.loads(a["rack_safety_json"])["tooth_force"]
    return {
        "deceleration_m_per_s2": m["deceleration_m_per_s2"],
        "distance_at_end_m": m["distance_at_end_m"],
        "speed_at_end_m_per_s": m["speed_at_end_m_per_s"],
        "mesh_force_mean_constant_phase_n": m["mean_mesh_force_n"],
        "mesh_force_peak_n": float(np.max(result.steady()["pinion_mesh_force"])),
        "tooth_force_utilisation": float(tooth["utilisation"]),
    }


def gradient_quantities(result) -> dict[str, float]:
    """The quantities of a gradient-change case, over the record after the run-in.

    ``mesh_force_mean_n`` and ``wheel_load_mean_n`` as :func:`rackfem.campaigns.sweep.key_scalars`;
    ``climb_out_safety_min`` and ``engagement_depth_min_m`` from ``rack_safety_json``
    (:mod:`rackfem.analysis.rack_safety`: the smallest climb-out safety of the pinion, the smallest
    distance of the pinion's working depth into the rack).
    """
    steady = result.steady()
    safety = json.loads(result.attrs["rack_safety_json"])
    wheels = np.column_stack([np.asarray(steady[f"wheel_{k}_normal_force"], dtype=float) for k in range(1, 9)])
    return {
        "mesh_force_mean_n": float(np.mean(steady["pinion_mesh_force"])),
        "wheel_load_mean_n": float(wheels.mean()),
        "climb_out_safety_min": float(safety["climb_out"]["safety_min"]),
        "engagement_depth_min_m": float(safety["engagement"]["depth_min_m"]),
    }


def rack_entry_quantities(result, scenario: Scenario) -> dict[str, float]:
    """The quantities of a rack-entry case, from ``rack_entry_json`` (:mod:`rackfem.simulation.rack_entry`) and the
    record: the peak tooth force from the arrival on, the largest tooth-top force and piece deflection, the engagement
    time (from the start of the running stage) and the mean adhesion traction (torque / wheel radius) from the end of the
    run-in to the arrival.

    Raises
    ------
    RuntimeError
        The record has no engagement.
    """
    info = json.loads(result.attrs["rack_entry_json"])
    if not info["engaged"]:
        raise RuntimeError("rack-entry regression case: the pinion did not engage in the record")
    t = result.time
    before = (t >= result.attrs["run_in_s"]) & (t < info["arrival_time_s"])
    return {
        "peak_tooth_force_n": float(info["peak_tooth_force_n"]),
        "max_top_force_n": float(info["max_top_force_n"]),
        "max_piece_deflection_m": float(info["max_piece_deflection_m"]),
        "engagement_time_s": float(info["engagement_time_s"]),
        "adhesion_traction_n": float(np.mean(result["rack_entry_adhesion_torque"][before]) / scenario.contact.wheel_radius_m),
    }


def curve_quantities(result) -> dict[str, float]:
    """The quantities of a curve case: ``mesh_force_mean_n`` over the record after the run-in, ``y_over_q_2m_max``
    and ``climb_out_safety_min`` from ``rack_safety_json`` (:mod:`rackfem.analysis.rack_safety`: the largest EN 14363
    2 m mean of Y/Q over the wheels, the pinion's smallest climb-out safety), and the means over the record's last
    0.5 s of the leading wheelset's lateral displacement and yaw and of the car body's lateral acceleration."""
    steady = result.steady()
    safety = json.loads(result.attrs["rack_safety_json"])
    t = np.asarray(result.time, dtype=float)
    late = t >= t[-1] - 0.5
    return {
        "mesh_force_mean_n": float(np.mean(steady["pinion_mesh_force"])),
        "y_over_q_2m_max": float(safety["y_over_q"]["max_abs"]),
        "wheelset_1_lateral_m": float(np.mean(np.asarray(result["wheelset_1_lateral_displacement"])[late])),
        "wheelset_1_yaw_rad": float(np.mean(np.asarray(result["wheelset_1_yaw"])[late])),
        "carbody_acc_y_mean_m_per_s2": float(np.mean(np.asarray(result["carbody_acc_y"])[late])),
        "climb_out_safety_min": float(safety["climb_out"]["safety_min"]),
    }


def curve_entry_quantities(result) -> dict[str, float]:
    """The quantities of a curve-entry case: those of :func:`curve_quantities` and ``dq_over_q_max``.

    ``dq_over_q_max`` is the largest wheel unloading ``(Q_0 - Q) / Q_0`` over the eight wheels against the
    static wheel load ``Q_0 = M g cos(theta) / 8`` of the whole vehicle, from ``rack_safety_json``
    (``dq_over_q.max_against_static``, :mod:`rackfem.analysis.rack_safety`: Q low-passed at 20 Hz, the
    maxima without the filter's end periods, the record after the run-in; as ``scenarios/curve_entry.py``).
    """
    safety = json.loads(result.attrs["rack_safety_json"])
    return {**curve_quantities(result), "dq_over_q_max": float(safety["dq_over_q"]["max_against_static"])}


def case_quantities(case: RegressionCase, result) -> dict[str, float]:
    """The stored quantities of ``case`` from its result (without the eigenfrequencies of a steady case)."""
    from rackfem.campaigns.sweep import key_scalars

    if case.kind == "braking":
        return braking_quantities(result, case.scenario())
    if case.kind == "gradient":
        return gradient_quantities(result)
    if case.kind == "rack_entry":
        return rack_entry_quantities(result, case.scenario())
    if case.kind == "curve":
        return curve_quantities(result)
    if case.kind == "curve_entry":
        return curve_entry_quantities(result)
    return key_scalars(result)


def compute_cases(cases: list[RegressionCase], workers: int | None = None, progress: bool = False) -> dict[str, dict[str, float]]:
    """Run the cases afresh (in a temporary directory, in parallel) and return their quantities.

    Raises
    ------
    RuntimeError
        A reference run failed.
    """
    from rackfem.campaigns.executor import RunSpec, run_campaign
    from rackfem.results.file import Result

    specs = [RunSpec(scenario_to_toml(c.scenario(), with_sources=False), c.speed_kmh, c.duration_s, c.name) for c in cases]
    with tempfile.TemporaryDirectory(prefix="rackfem-regress-") as tmp:
        outcomes = run_campaign(specs, tmp, workers=workers or min(len(specs), os.cpu_count() or 1), progress=progress)
        failed = [f"{o.spec.label}: {o.error}" for o in outcomes if o.status == "failed"]
        if failed:
            raise RuntimeError("regression run(s) failed: " + "; ".join(failed))
        values = {}
        for c, o in zip(cases, outcomes):
            result = Result.load(o.path)
            values[c.name] = case_quantities(c, result)
            _warn_if_chattering(c.name, result)
    for c in cases:
        if c.kind == "steady":
            values[c.name].update(vehicle_eigenfrequencies(c.scenario()))
    return values


def _warn_if_chattering(case: str, result) -> None:
    """Log a warning when the case's run is flagged by the numerical chatter check (docs/model.md,
    "Numerical chatter check"): its quantities are compared all the same, but are not valid."""
    from rackfem.simulation.stability import chatter_summary, result_chatter

    check = result_chatter(result.attrs)
    if check is not None and check.get("available") and not check["passed"]:
        log.warning("regression case %s: %s", case, chatter_summary(check))


@dataclasses.dataclass(frozen=True)
class Check:
    """One compared quantity."""

    case: str
    quantity: str
    unit: str
    reference: float
    value: float
    rtol: float
    atol: float

    @property
    def tolerance(self) -> float:
        """Allowed absolute difference."""
        return self.atol + self.rtol * abs(self.reference)

    @property
    def ok(self) -> bool:
        """Within tolerance."""
        return abs(self.value - self.reference) <= self.tolerance


def _unit(quantity: str) -> str:
    from rackfem.campaigns.sweep import SCALAR_UNITS

    return {**SCALAR_UNITS, **UNITS}.get(quantity, "")


def reference_document(case: RegressionCase, values: dict[str, float], reason: str) -> dict:
    """The JSON document of a case's reference: definition, provenance, values with tolerances."""
    import exudyn

    return {
        "case": case.name,
        "definition": case.as_dict(),
        "provenance": {"rackfem_version": __version__, "exudyn_version": exudyn.__version__, "numpy_version": np.__version__,
                       "machine": f"{platform.system()} {platform.machine()} {platform.processor()}".strip(),
                       "python": platform.python_version(),
                       "created_utc": _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds"), "reason": reason},
        "quantities": {q: {"value": values[q], "unit": _unit(q), "rtol": rtol, "atol": atol, "why": why}
                       for q, (rtol, atol, why) in case.tolerances().items()},
    }


def compare(case: RegressionCase, values: dict[str, float], reference: dict) -> list[Check]:
    """Compare fresh values with a reference document, using the tolerances stored in it.

    Raises
    ------
    RackfemUserError
        The reference was made for another definition of the case (rerun with ``--update``).
    """
    if reference.get("definition") != json.loads(json.dumps(case.as_dict())):
        raise RackfemUserError(f"regression reference '{case.name}' was made for another case definition "
                               f"({reference.get('definition')}); rerun with --update")
    checks = []
    for q, ref in reference["quantities"].items():
        checks.append(Check(case.name, q, ref.get("unit", ""), float(ref["value"]), float(values.get(q, math.nan)),
                            float(ref["rtol"]), float(ref["atol"])))
    return checks


def _select(names: list[str] | None) -> list[RegressionCase]:
    if not names:
        return list(CASES)
    by_name = {c.name: c for c in CASES}
    unknown = [n for n in names if n not in by_name]
    if unknown:
        raise RackfemUserError(f"unknown regression case '{unknown[0]}'; expected one of {', '.join(by_name)}")
    return [by_name[n] for n in names]


def run_regression(names: list[str] | None = None, ref_dir: str | Path | None = None, update: bool = False,
                   reason: str = "", workers: int | None = None, progress: bool = False) -> list[Check]:
    """Run the regression cases and compare them with (or, with ``update``, rewrite) the references.

    Parameters
    ----------
    names
        Case names (default: all of :data:`CASES`).
    ref_dir
        Directory of the reference JSON files (default :func:`reference_dir`).
    update
        Rewrite the references with the fresh values instead of comparing.
    reason
        Why the references change (stored in them with ``update``).
    workers
        Local worker processes (default: one per case, at most the core count).
    progress
        Show a progress bar.

    Returns
    -------
    list of Check
        One per case and quantity (with ``update`` the fresh values against themselves).

    Raises
    ------
    RackfemUserError
        Unknown case, or a missing reference (run with ``update``).
    """
    cases = _select(names)
    ref_dir = Path(ref_dir) if ref_dir is not None else reference_dir()
    docs = {}
    if not update:
        for c in cases:
            path = ref_dir / f"{c.name}.json"
            if not path.is_file():
                raise RackfemUserError(f"{path}: no regression reference; create it with `rackfem regress --update`")
            docs[c.name] = json.loads(path.read_text())
    values = compute_cases(cases, workers=workers, progress=progress)
    checks = []
    for c in cases:
        if update:
            ref_dir.mkdir(parents=True, exist_ok=True)
            doc = reference_document(c, values[c.name], reason)
            path = ref_dir / f"{c.name}.json"
            atomic_write_json(path, doc, end="\n")
            log.info("wrote %s", path)
            docs[c.name] = doc
        checks += compare(c, values[c.name], docs[c.name])
    return checks


def format_checks(checks: list[Check]) -> str:
    """A table of the comparison, one line per quantity."""
    head = f"{'case':<19s} {'quantity':<32s} {'reference':>14s} {'fresh':>14s} {'diff':>11s} {'tolerance':>10s} {'unit':<17s} result"
    lines = [head, "-" * len(head)]
    for c in checks:
        lines.append(f"{c.case:<19s} {c.quantity:<32s} {c.reference:>14.6g} {c.value:>14.6g} {c.value - c.reference:>+11.3g} "
                     f"{c.tolerance:>10.3g} {c.unit:<17s} {'ok' if c.ok else 'FAIL'}")
    return "\n".join(lines)
