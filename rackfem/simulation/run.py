"""The paper's two-stage simulation at one speed.

Stage 1 (equilibrium): the train stands on the gradient, the pinion locked, held by the rack
against gravity and the running resistance of the stage-2 speed (a load on the car body, so that
stage 2 starts from the steady running load state). By default the static balance is solved by
Newton (:mod:`rackfem.simulation.statics`) and followed by a short dynamic settle; the
alternative integrates the stage with temporarily stronger suspension damping. The stage ends
when the load balance has settled (the residual is reported), or fails.
Stage 2 (running): the pinion speed is prescribed (v / pitch radius) through the drive line
(or the bogie mounting of ``vehicle.pinion_mount = "bogie"``), gravity stays tilted by the
gradient. The bodies start the stage with the matching rolling velocities (forward speed v,
wheel spin v / r): there is no speed ramp, the train starts in its running state. Signals are recorded from the start of the stage at the
step rate and decimated with an anti-alias filter; the run-in lasts at least ``solver.run_in_s``
and is extended until the car-body pitch rate has stayed below
``solver.run_in_pitch_rate_rad_per_s`` for 0.2 s (at most ``solver.run_in_max_s``). Analyses skip
the run-in actually used (result attribute ``run_in_s``).
"""

from __future__ import annotations

import json
import logging
import math
import time as _time
import numpy as np

from rackfem import __version__
from rackfem.errors import ArgumentError, RackfemUserError, SolverDivergedError
from rackfem.results.file import Result
from rackfem.scenario import Scenario, scenario_to_toml
from rackfem.simulation.recorder import Recorder
from rackfem.simulation.drive import drive_attributes
from rackfem.simulation.system import TrainTrackSystem, build_system
from rackfem.vehicle.builder import GRAVITY_M_PER_S2

log = logging.getLogger(__name__)

RUN_IN_WINDOW_S = 0.2   # the pitch-rate criterion looks at the last 0.2 s of the run-in
RUN_IN_STEP_S = 0.1     # extension step of the run-in

DIVERGENCE_CAUSES = (
    "likely causes: the time step is too large for the contact or mesh stiffness (try solver.time_step_s = 5e-5), "
    "a contact or mesh stiffness far off its physical value, an initial state far from equilibrium "
    "(solver.equilibrium_duration_s too short), or a car running off the end of the track"
)


def _simulation_settings(scenario: Scenario, t0: float, t1: float):
    import exudyn as exu

    s = scenario.solver
    sims = exu.SimulationSettings()
    sims.timeIntegration.startTime = t0
    sims.timeIntegration.endTime = t1
    sims.timeIntegration.numberOfSteps = max(1, int(round((t1 - t0) / s.time_step_s)))
    sims.timeIntegration.verboseMode = 0
    sims.timeIntegration.newton.useModifiedNewton = True
    sims.timeIntegration.newton.relativeTolerance = s.newton_relative_tolerance
    sims.timeIntegration.newton.absoluteTolerance = 1e-6
    sims.timeIntegration.generalizedAlpha.spectralRadius = s.spectral_radius
    sims.timeIntegration.generalizedAlpha.computeInitialAccelerations = True
    sims.linearSolver.solverType = exu.LinearSolverType.EigenSparse
    sims.solution.file.write = False
    sims.solution.sensors.writePeriod = s.time_step_s
    sims.show.computationTime = False
    return sims


def _solve(system: TrainTrackSystem, scenario: Scenario, t0: float, t1: float) -> None:
    import exudyn as exu

    mbs = system.mbs
    sims = _simulation_settings(scenario, t0, t1)
    solver = exu.MainSolverImplicitSecondOrder()
    try:
        ok = solver.SolveSystem(mbs, sims)
    except Exception as exc:  # Exudyn raises RuntimeError / ValueError on Newton failure
        if "USER FUNCTION" in str(exc):  # a bug in rackfem's own pre-step, not a diverging solver
            raise RuntimeError(f"the coupling function failed: {exc}") from None
        raise SolverDivergedError(f"the solver failed between t = {t0:.4f} and {t1:.4f} s ({exc}); {DIVERGENCE_CAUSES}") from None
    diverged = system.coupling.state.diverged
    if diverged:
        raise SolverDivergedError(f"{diverged}; {DIVERGENCE_CAUSES}")
    if not ok:
        raise SolverDivergedError(f"the solver stopped before t = {t1:.4f} s; {DIVERGENCE_CAUSES}")
    it = solver.it
    system.newton_iterations += int(it.newtonStepsCount)
    system.jacobian_updates += int(it.newtonJacobiCount)
    q = mbs.systemData.GetODE2Coordinates()
    if not np.all(np.isfinite(q)):
        raise SolverDivergedError(f"non-finite state at t = {t1:.4f} s; {DIVERGENCE_CAUSES}")
    # continue from the current state
    mbs.systemData.SetSystemState(mbs.systemData.GetSystemState(exu.ConfigurationType.Current), exu.ConfigurationType.Initial)


def load_balance_residual(system: TrainTrackSystem) -> float:
    """Relative residual |sum N + sum F_mesh,z - M g cos(theta) cos(phi)| / (M g cos(theta) cos(phi)) at the current
    state (the sums over the wheels and the pinions; phi the cant angle of a steady curve, else 0)."""
    st = system.coupling.state
    v = system.scenario.vehicle
    mgc = v.total_mass_kg * GRAVITY_M_PER_S2 * math.cos(system.scenario.track.gradient_rad)
    pl = system.coupling.profile_loads
    if pl is not None and pl.curved:  # at rest on a cant: the rails carry M g cos(theta) cos(phi) normal to the track plane
        mgc *= pl.cos_phi
    return abs(float(np.sum(st.wheel_normal_n)) + float(np.sum(st.pinion_mesh_fz_n)) - mgc) / mgc


def _settle(system: TrainTrackSystem, scenario: Scenario, t0: float, duration_s: float) -> tuple[float, float]:
    """Integrate stage 1 from ``t0`` for ``duration_s`` and extend it in half-duration steps (up to
    3 x in all) while the load-balance residual exceeds ``solver.equilibrium_residual_tolerance``.

    Returns the end time and the residual."""
    sol = scenario.solver
    t_end = t0 + duration_s
    _solve(system, scenario, t0, t_end)
    residual = load_balance_residual(system)
    while residual > sol.equilibrium_residual_tolerance and t_end < t0 + 3.0 * duration_s - 1e-9:
        log.info("stage 1 not settled at %.2f s (residual %.2e); extending", t_end, residual)
        _solve(system, scenario, t_end, t_end + 0.5 * duration_s)
        t_end += 0.5 * duration_s
        residual = load_balance_residual(system)
    return t_end, residual


def equilibrate(system: TrainTrackSystem, scenario: Scenario) -> tuple[float, float, float]:
    """Stage 1: the train at rest, pinion locked, until the load balance settles.

    ``solver.stage1_method = "static"``: a Newton solve of the static balance
    (:func:`rackfem.simulation.statics.solve_static_equilibrium`), then a dynamic settle of
    ``solver.settle_duration_s`` with the settling damping on (it removes what the staggered
    contact law does differently from the exact static forces). If the Newton solve fails, the
    dynamic method is used instead (logged). ``"dynamic"``: the settling damping on for
    ``solver.equilibrium_duration_s``. Either way the duration is extended in half-duration
    steps (up to 3 x) while the load-balance residual exceeds
    ``solver.equilibrium_residual_tolerance``.

    Returns
    -------
    t_settled_s, residual, max_body_speed_m_per_s

    Raises
    ------
    SolverDivergedError
        The residual stays above the tolerance.
    """
    sol = scenario.solver
    duration = sol.equilibrium_duration_s
    system.stage1_method = "dynamic"
    if sol.stage1_method == "static":
        from rackfem.simulation.statics import StaticSolveError, solve_static_equilibrium

        try:
            system.static_info = solve_static_equilibrium(system, scenario)
            duration = sol.settle_duration_s
            system.stage1_method = "static"
        except StaticSolveError as exc:
            log.warning("static stage 1 failed (%s); integrating stage 1 dynamically for %.2f s", exc, duration)
            import exudyn as exu

            sd = system.mbs.systemData  # back to the built initial state
            sd.SetSystemState(sd.GetSystemState(exu.ConfigurationType.Initial), exu.ConfigurationType.Current)
    system.set_stage1_damping(True)
    t_settled, residual = _settle(system, scenario, 0.0, duration)
    system.set_stage1_damping(False)
    qd = system.mbs.systemData.GetODE2Coordinates_t()
    max_speed = float(np.max(np.abs(qd[system.coupling.vidx][:, :3])))
    log.info("stage 1 (%s) settled at %.2f s: load balance residual %.2e, max body speed %.2e m/s", system.stage1_method,
             t_settled, residual, max_speed)
    if residual > sol.equilibrium_residual_tolerance:
        raise SolverDivergedError(f"stage 1 did not settle: load balance residual {residual:.2e} > "
                                  f"{sol.equilibrium_residual_tolerance:.1e} after {t_settled:.2f} s; {DIVERGENCE_CAUSES}; "
                                  f"else raise solver.equilibrium_duration_s or check the suspension parameters")
    return t_settled, residual, max_speed


def run_two_stage(scenario: Scenario, speed_m_per_s: float, duration_s: float | None = None, progress=None,
                  wheelset_lateral_offsets_m=None, seed: int | None = None) -> Result:
    """Run stage 1 (equilibrium) and stage 2 (running at ``speed_m_per_s``) and return the signals.

    Parameters
    ----------
    scenario
        Resolved scenario.
    speed_m_per_s
        Train speed of the running stage (m/s, > 0); the result keeps it in km/h as ``attrs["speed_kmh"]``.
    duration_s
        Recorded time after the run-in; default ``study.duration_s``.
    progress
        Optional callable ``progress(simulated_time_done_s, simulated_time_total_s)``.
    wheelset_lateral_offsets_m
        Optional lateral displacement (m, +y left) given to wheelsets 1-4 at the start of the
        running stage (stability checks: a released wheelset must be re-centred by its profile).
    seed
        Excitation seed replacing ``irregularity.seed`` (a study gives every run its own,
        :func:`rackfem.excitation.builder.run_seed`); stored in the result attributes as ``seed``.

    Raises
    ------
    ArgumentError
        Non-physical speed or duration (naming ``speed_m_per_s`` or ``duration_s``).
    RackfemUserError
        A run longer than the track.
    SolverDivergedError
        The integration diverged; the message names the likely causes.
    """
    if not (isinstance(speed_m_per_s, (int, float)) and speed_m_per_s > 0 and math.isfinite(speed_m_per_s)):
        raise ArgumentError(f"expected a finite speed > 0 m/s, got {speed_m_per_s}", "speed_m_per_s")
    duration = scenario.study.duration_s if duration_s is None else duration_s
    if not duration > 0:
        raise ArgumentError(f"expected a duration > 0 s, got {duration}", "duration_s")
    v = speed_m_per_s
    speed_kmh = round(v * 3.6, 9)  # for messages and attrs: the caller's km/h without the round-off of / 3.6 * 3.6
    sol = scenario.solver
    lay_start = scenario.study.start_position_m + scenario.vehicle.bogie_spacing_m + scenario.vehicle.wheelbase_m
    travel = v * (sol.run_in_s + duration)
    ring = scenario.track.layout == "ring"
    if ring:  # the ring travels with the train: it must hold the train, not the run
        from rackfem.track.window import check_ring_fits

        check_ring_fits(scenario.track, scenario.vehicle.bogie_spacing_m + scenario.vehicle.wheelbase_m, scenario.file)
    elif lay_start + travel > scenario.track.length_m - 1.0:
        raise RackfemUserError(f"the run ({travel:.1f} m at {speed_kmh:g} km/h) leaves the {scenario.track.length_m} m track: "
                               f"shorten the record, or raise track.length_m / lower study.start_position_m")
    # the run-in may be extended up to run_in_max_s, as far as the track allows
    room_s = math.inf if ring else (scenario.track.length_m - 1.0 - lay_start) / v - duration
    run_in_cap = max(sol.run_in_s, min(sol.run_in_max_s, room_s))
    if seed is not None:
        from rackfem.scenario import apply_overrides

        scenario = apply_overrides(scenario, {"irregularity": {"seed": seed}}, "override")
    from rackfem.excitation.builder import run_distance_m

    entry_on = scenario.rack_entry.enabled
    if entry_on and scenario.rack_entry.entry_chainage_m <= v * sol.run_in_s:
        from rackfem.errors import ScenarioError

        raise ScenarioError(f"the entry piece must lie beyond the run-in: {v * sol.run_in_s:.2f} m at {speed_kmh:g} km/h "
                            f"(solver.run_in_s = {sol.run_in_s:g} s)", scenario.file, "rack_entry.entry_chainage_m")
    t_wall = _time.perf_counter()
    system = build_system(scenario, v, run_distance_m(scenario, v, duration))
    entry = system.rack_entry
    # record at the step rate, decimate to the sensor rate with an anti-alias filter
    decimation = max(1, int(round(1.0 / (sol.sample_rate_hz * sol.time_step_s))))
    if 1.0 / sol.time_step_s < 0.999 * sol.sample_rate_hz:
        log.warning("the step rate %.0f Hz is below solver.sample_rate_hz = %.0f Hz: signals are stored at the step rate",
                    1.0 / sol.time_step_s, sol.sample_rate_hz)
    rec = Recorder(system, 1, 0.0, decimation, capacity=int((run_in_cap + duration) / sol.time_step_s) + 16)
    stage1 = sol.settle_duration_s if sol.stage1_method == "static" else sol.equilibrium_duration_s
    t_total = [stage1 + sol.run_in_s + duration]

    def cb(mbs, t):
        rec(mbs, t)
        if entry is not None and rec.active:  # the entry's signals at the recorder's steps
            entry.record(mbs)
        if progress is not None and int(round(t / sol.time_step_s)) % 200 == 0:
            progress(t, t_total[0])

    system.coupling.callback = cb  # the recorder needs the built system: attached afterwards
    t_settled, residual, max_speed = equilibrate(system, scenario)
    t1 = t_settled
    rec.t_start = t1
    t_total[0] = t1 + sol.run_in_s + duration
    # stage 2: the train rolls at the prescribed speed from the first step of the stage
    system.start_running(v, t1)
    if wheelset_lateral_offsets_m is not None:
        system.offset_wheelsets_laterally(np.asarray(wheelset_lateral_offsets_m, dtype=float))
    rec.active = True
    # run-in: at least solver.run_in_s, then until the car-body pitch rate has settled
    threshold = sol.run_in_pitch_rate_rad_per_s
    window = min(RUN_IN_WINDOW_S, sol.run_in_s) if sol.run_in_s > 0 else 0.0
    run_in = sol.run_in_s
    if run_in > 0:
        _solve(system, scenario, t1, t1 + run_in)
    pitch_rate = rec.max_abs_recent("carbody_pitch_rate", window, sol.time_step_s) if run_in > 0 else 0.0
    while pitch_rate > threshold and run_in + RUN_IN_STEP_S <= run_in_cap + 1e-9 and entry is None:  # the entry: run-in fixed
        t_total[0] = t1 + run_in + RUN_IN_STEP_S + duration  # the progress total grows with the run-in
        _solve(system, scenario, t1 + run_in, t1 + run_in + RUN_IN_STEP_S)
        run_in += RUN_IN_STEP_S
        window = RUN_IN_WINDOW_S
        pitch_rate = rec.max_abs_recent("carbody_pitch_rate", window, sol.time_step_s)
    criterion_met = bool(pitch_rate <= threshold)
    if not criterion_met and system.coupling.excitation is not None:
        # on an excited track the car body keeps pitching with the track geometry: the forced response,
        # not a start transient, stays above the threshold (the criterion detects transients on a smooth track)
        log.info("run-in %.2f s (its maximum): the car-body pitch rate %.2e rad/s is the forced response to the track "
                 "excitation, above the transient threshold %.1e", run_in, pitch_rate, threshold)
    elif not criterion_met:
        log.warning("run-in: the car-body pitch rate is still %.2e rad/s (> %.1e) after %.2f s (the most the track "
                    "allows or solver.run_in_max_s); the analysed record starts with a transient", pitch_rate, threshold,
                    run_in)
    else:
        log.info("run-in %.2f s: car-body pitch rate %.2e rad/s <= %.1e", run_in, pitch_rate, threshold)
    t_end = t1 + run_in + duration
    t_total[0] = t_end
    _solve(system, scenario, t1 + run_in, t_end)
    chatter = numerical_chatter(rec, scenario)
    wall = _time.perf_counter() - t_wall
    sig = rec.signals()
    units = rec.units
    if entry is not None:
        from rackfem.results.signals import RACK_ENTRY_SIGNALS

        sig.update(entry.signals(decimation))
        units = {**units, **{x.name: x.unit for x in RACK_ENTRY_SIGNALS}}
    import exudyn as exu

    attrs = {
        "rackfem_version": __version__,
        "exudyn_version": exu.__version__,
        "speed_kmh": float(speed_kmh),
        "seed": int(scenario.irregularity.seed),
        "gradient_permille": float(scenario.track.gradient_permille),
        "scenario_toml": scenario_to_toml(scenario),
        "sample_rate_hz": 1.0 / (decimation * sol.time_step_s),
        "decimation": f"{decimation}:1 from the step rate, zero-phase Kaiser FIR, stopband >= 80 dB from the output Nyquist"
                      if decimation > 1 else "none (stored at the step rate)",
        "run_in_s": float(run_in),
        "run_in_criterion": (f"max |car-body pitch rate| over the last {window:g} s of the run-in <= {threshold:g} rad/s, "
                             f"run-in at least {sol.run_in_s:g} s and at most {run_in_cap:g} s"),
        "run_in_criterion_met": criterion_met,
        "run_in_carbody_pitch_rate_rad_per_s": pitch_rate,
        "stage1_method": system.stage1_method,
        "stage1_load_balance_residual": residual,
        "stage1_max_body_speed_m_per_s": max_speed,
        "stage1_duration_s": t1,
        "wall_time_s": wall,
        "newton_iterations": system.newton_iterations,
        "jacobian_updates": system.jacobian_updates,
        "simulated_time_s": t_end,
        "numerical_chatter_json": json.dumps(chatter.as_dict()),
        "numerical_chatter_passed": bool(chatter.passed),
        **drive_attributes(system.coupling.drive),
    }
    if entry is not None:
        from rackfem.simulation.rack_entry import rack_entry_json

        attrs["rack_entry_json"] = rack_entry_json(entry)
    result = Result(signals=sig, units=units, attrs=attrs)
    safety = rack_safety_json(result, scenario)
    if chatter.available and not chatter.passed:  # the indices are computed, but not valid from the flagged time on
        indices = json.loads(safety)
        if "notes" in indices:
            indices["notes"].append(f"numerical chatter from t = {chatter.first_time_s:.2f} s ({chatter.first_signal}): the "
                                    "wheel forces and these indices are not valid from there on (numerical_chatter_json)")
            safety = json.dumps(indices, default=float)
    result.attrs["rack_safety_json"] = safety
    return result


def numerical_chatter(rec: Recorder, scenario: Scenario):
    """The numerical chatter check (:func:`rackfem.simulation.stability.chatter_check`) of the running stage:
    every wheel normal force at the step rate against the static wheel load M g cos(theta) / n_wheels (the
    pinion mesh forces reported alongside, not checked); a flagged run is logged as a warning naming the
    signal, the time and the cause."""
    from rackfem.analysis.rack_safety import nominal_static_wheel_load_n
    from rackfem.simulation import stability

    rows = rec.rows

    def columns(quantity: str) -> dict[str, np.ndarray]:
        return {s.name: rows[:, rec.names.index(s.name)] for s in rec.registry if s.quantity == quantity}

    q0 = nominal_static_wheel_load_n(scenario, rec.topology.n_wheels)
    t0 = float(rows[0, 0]) if len(rows) else 0.0
    check = stability.chatter_check(columns("wheel_normal_force"), scenario.solver.time_step_s, q0, t0_s=t0,
                                    monitored=columns("pinion_mesh_force"))
    if not check.available:
        log.info("numerical chatter check not done: %s", check.reason)
    elif not check.passed:
        log.warning("%s", stability.chatter_summary(check.as_dict()))
    else:
        log.info("%s", stability.chatter_summary(check.as_dict()))
    return check


def rack_safety_json(result: Result, scenario: Scenario) -> str:
    """The rack safety indices of a run (:func:`rackfem.analysis.rack_safety.rack_safety_indices`) as a JSON
    string, the result attribute ``rack_safety_json``; ``{"available": false, "reason": ...}`` when they
    cannot be computed for this vehicle or record (logged)."""
    import json

    from rackfem.analysis.rack_safety import rack_safety_indices

    try:
        indices = rack_safety_indices(result, scenario)
    except (KeyError, ValueError, IndexError) as exc:
        log.warning("rack safety indices not computed: %s", exc)
        indices = {"available": False, "reason": f"{type(exc).__name__}: {exc}"}
    return json.dumps(indices, default=float)
