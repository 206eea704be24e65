"""Benchmarks: wall seconds per simulated second of the reference models, with model sizes.

* track alone: the default FE track (a 45 m ring, track.layout = "ring": two rails, rack bar, sleepers,
  ballast) at h = 1e-4 s, free or with 8 wheel loads and a pinion load moving at 30 km/h written every step,
  and beside it a plain pre-factorised implicit Newmark step on the same matrices (banded
  Cholesky after a reverse Cuthill-McKee ordering, in Python): the ratio shows how close
  Exudyn's solve is to what one implicit step of this size costs;
* the whole rigid train on that track at 30 km/h (two-stage run; only the running stage is timed);
* the same with 4 flexible (modal) wheelsets, and with 4 flexible wheelsets + a flexible
  (clamped-bore modal) pinion;
* the marginal wall per simulated second of a whole run (wall of a 2 s run minus a 1 s run,
  after a warm-up run in the same process: numba compiled, meshes reduced), for every coupling
  scheme (and every ``solver.contact_predictor`` of the staggered one) back to back, and the fixed cost of a run (process start to the first step of stage 2,
  measured on a fresh process after a warm-up process, split into start-up and imports, build and
  stage 1; ``rackfem bench --fixed-cost`` prints only it, for the rigid and the full flexible default).

Run with ``rackfem bench`` (or ``python benchmarks/bench_track.py``). Numbers depend on the
machine's load (printed with them); run them on a quiet machine.
"""

from __future__ import annotations

import json
import math
import os
import subprocess
import sys
import time

import exudyn as exu
import numpy as np

from rackfem.scenario import apply_overrides, default_scenario
from rackfem.track import LEFT_RAIL, RACK, RIGHT_RAIL, add_track_to_mbs, build_track_model, configure_simulation_settings


def bench_track(duration_s: float = 0.5, time_step_s: float = 1.0e-4, moving_load: bool = False,
                  separate_force_objects: bool = False) -> dict:
    """Simulate the default track and time it.

    Parameters
    ----------
    duration_s
        Simulated time (s).
    time_step_s
        Step size (s).
    moving_load
        Write 8 wheel loads and a pinion load moving at 30 km/h in a pre-step.
    separate_force_objects
        Passed to :func:`rackfem.track.add_track_to_mbs`.

    Returns
    -------
    dict
        ``seconds_per_simulated_second``, ``build_s``, model size and solver counters.
    """
    t0 = time.perf_counter()
    model = build_track_model(default_scenario().track)
    sc = exu.SystemContainer()
    mbs = sc.AddSystem()
    track = add_track_to_mbs(mbs, model, separate_force_objects=separate_force_objects)
    mbs.Assemble()
    build_s = time.perf_counter() - t0

    if moving_load:
        speed = 30.0 / 3.6
        # wheelsets at 8, 10.4, 19, 21.4 m; pinion between the first two
        wheel_x = np.repeat([8.0, 10.4, 19.0, 21.4], 2)
        beams = np.array([LEFT_RAIL, RIGHT_RAIL] * 4 + [RACK])
        x0 = np.concatenate([wheel_x, [9.2]])
        fz = np.array([-55e3] * 8 + [-14e3])

        n = model.n_dofs

        def pre_step(mbs_, t):
            q, q_t = track.coordinates()
            sf = model.shape_functions(beams, x0 + speed * t)
            sf.evaluate(q), sf.evaluate(q_t)  # what a contact model reads
            idx, val = sf.nodal_load(fz, 2e3)
            track.set_forces(np.bincount(idx, val, minlength=n))
            return True

        mbs.SetPreStepUserFunction(pre_step)

    settings = configure_simulation_settings(exu.SimulationSettings(), time_step_s=time_step_s, end_time_s=duration_s)
    t0 = time.perf_counter()
    ok = mbs.SolveDynamic(settings)
    wall = time.perf_counter() - t0
    q, _ = track.coordinates()
    it = mbs.sys["dynamicSolver"].it
    return {
        "ok": bool(ok) and bool(np.all(np.isfinite(q))),
        "seconds_per_simulated_second": wall / duration_s,
        "build_s": build_s,
        "n_coordinates": model.n_dofs,
        "n_nodes": len(track.node_numbers),
        "n_blocks": len(track.block_objects),
        "n_force_objects": len(track.force_objects),
        "nnz_mass_damping_stiffness": (model.mass_matrix.nnz, model.damping_matrix.nnz, model.stiffness_matrix.nnz),
        "newton_iterations": int(it.newtonStepsCount),
        "jacobians": int(it.newtonJacobiCount),
        "steps": int(round(duration_s / time_step_s)),
        "fast_build": getattr(exu, "_compiledModuleName", "?") == "exudynCPPfast",
    }


def bench_train(duration_s: float = 0.5, speed_m_per_s: float = 30.0 / 3.6, wheelsets: str = "rigid", pinion: str = "rigid",
                cutoff_hz: float | None = None) -> dict:
    """Time the running stage of the whole train model on the default track.

    Parameters
    ----------
    duration_s
        Simulated time of the running stage (s).
    speed_m_per_s
        Train speed (m/s; default 30 km/h).
    wheelsets
        ``"rigid"`` or ``"flexible"`` (modal wheelsets, :mod:`rackfem.flex.modal_body`;
        coarse mesh, scenario defaults for the modes).
    pinion
        ``"rigid"`` or ``"flexible"`` (clamped-bore modes, :class:`rackfem.flex.modal_body.ModalPinion`).
    cutoff_hz
        ``flex.cutoff_hz`` of the wheelset modes (None: the scenario default, 1000 Hz); the pinion
        keeps its modes below ``flex.pinion_cutoff_hz`` (default 1500 Hz: the first in-plane mode
        lies at 1224 Hz, the staggered mesh is stable below 1.6 kHz).

    Returns
    -------
    dict
        ``seconds_per_simulated_second`` of the running stage, the model size and solver counters.
    """
    from rackfem.simulation import run as run_mod
    from rackfem.simulation.system import build_system

    flex = {"wheelsets": wheelsets, "pinion": pinion}
    if cutoff_hz is not None:
        flex["cutoff_hz"] = float(cutoff_hz)
    scenario = apply_overrides(default_scenario(), {"solver": {"equilibrium_duration_s": 0.3}, "flex": flex}, "bench")
    t0 = time.perf_counter()
    system = build_system(scenario, speed_m_per_s)
    build_s = time.perf_counter() - t0
    t1, _, _ = run_mod.equilibrate(system, scenario)
    system.start_running(speed_m_per_s, t1)
    n0 = system.newton_iterations
    t0 = time.perf_counter()
    run_mod._solve(system, scenario, t1, t1 + duration_s)
    wall = time.perf_counter() - t0
    steps = int(round(duration_s / scenario.solver.time_step_s))
    # cost of the Python coupling alone, evaluated on the final state
    q = np.array(system.mbs.systemData.GetODE2Coordinates())
    qd = np.array(system.mbs.systemData.GetODE2Coordinates_t())
    n_eval = 2000
    t2 = time.perf_counter()
    for _ in range(n_eval):
        system.coupling.evaluate(q, qd, t1 + duration_s)
    coupling_us = (time.perf_counter() - t2) / n_eval * 1e6
    return {
        "seconds_per_simulated_second": wall / duration_s,
        "coupling_us_per_step": coupling_us,
        "build_s": build_s,
        "n_ode2": len(q),
        "n_track_coordinates": system.track.n_dofs,
        "n_vehicle_bodies": len(system.vehicle.bodies),
        "n_modal_coordinates": ((0 if system.flex is None else 4 * system.flex.n_modes)
                                + (0 if system.flex_pinion is None else system.flex_pinion.n_modes)),
        "n_pinion_modes": 0 if system.flex_pinion is None else system.flex_pinion.n_modes,
        "newton_iterations_per_step": (system.newton_iterations - n0) / steps,
        "steps": steps,
    }


def bench_plain_newmark(duration_s: float = 0.5, time_step_s: float = 1.0e-4) -> dict:
    """A plain implicit Newmark step (average acceleration) on the default track's M, C, K, pre-factorised.

    The effective matrix ``K + 2/h C + 4/h^2 M`` is reordered by reverse Cuthill-McKee, factorised
    once as a banded Cholesky (``scipy.linalg.cholesky_banded``) and every step costs two sparse
    products and one banded solve, written in Python (no contact, constant gravity load, from
    the static solution): the cost of one implicit step of this size.

    Returns
    -------
    dict
        ``seconds_per_simulated_second``, ``bandwidth``, ``n_coordinates``, ``factorise_s``.
    """
    import scipy.linalg as sla
    from scipy.sparse.csgraph import reverse_cuthill_mckee

    model = build_track_model(default_scenario().track)
    m, c, k = (a.tocsr() for a in (model.mass_matrix, model.damping_matrix, model.stiffness_matrix))
    h = time_step_s
    beta, gamma = 0.25, 0.5
    t0 = time.perf_counter()
    a_eff = (k + (gamma / (beta * h)) * c + (1.0 / (beta * h * h)) * m).tocsr()
    perm = reverse_cuthill_mckee(a_eff, symmetric_mode=True)
    ap = a_eff[perm][:, perm].tocoo()
    bw = int(np.max(np.abs(ap.row - ap.col)))
    n = a_eff.shape[0]
    ab = np.zeros((bw + 1, n))
    upper = ap.col >= ap.row
    ab[bw + ap.row[upper] - ap.col[upper], ap.col[upper]] = ap.data[upper]
    chol = sla.cholesky_banded(ab)
    factorise_s = time.perf_counter() - t0
    f = model.unit_gravity_load * model.gravity_normal_m_per_s2(9.81)
    u = model.static_solution(f)
    v = np.zeros(n)
    a = np.zeros(n)
    mp = m[perm][:, perm].tocsr()
    cp = c[perm][:, perm].tocsr()
    fp, u, v, a = f[perm], u[perm], v, a
    u_static = u.copy()
    steps = int(round(duration_s / h))
    a0, a2, a3 = 1.0 / (beta * h * h), 1.0 / (beta * h), 1.0 / (2.0 * beta) - 1.0
    a1, a4, a5 = gamma / (beta * h), gamma / beta - 1.0, h * (gamma / (2.0 * beta) - 1.0)
    t0 = time.perf_counter()
    for _ in range(steps):
        rhs = fp + mp @ (a0 * u + a2 * v + a3 * a) + cp @ (a1 * u + a4 * v + a5 * a)
        u_new = sla.cho_solve_banded((chol, False), rhs, check_finite=False)
        a_new = a0 * (u_new - u) - a2 * v - a3 * a
        v = v + h * ((1.0 - gamma) * a + gamma * a_new)
        u, a = u_new, a_new
    wall = time.perf_counter() - t0
    return {"seconds_per_simulated_second": wall / duration_s, "bandwidth": bw, "n_coordinates": n,
            "factorise_s": factorise_s, "ok": bool(np.all(np.isfinite(u))),
            "max_drift_from_static_m": float(np.max(np.abs(u - u_static)))}


def _train_scenario(wheelsets: str = "rigid", pinion: str = "rigid", extra: dict | None = None):
    flex = {"wheelsets": wheelsets, "pinion": pinion}
    over = {"flex": flex}
    for key, val in (extra or {}).items():
        over.setdefault(key, {}).update(val)
    return apply_overrides(default_scenario(), over, "bench")


def marginal_cost(wheelsets: str = "rigid", pinion: str = "rigid", speed_m_per_s: float = 30.0 / 3.6, short_s: float = 1.0,
                  long_s: float = 2.0, warmup_s: float = 0.1, extra: dict | None = None) -> dict:
    """Marginal wall per simulated second of whole runs: (wall(long_s) - wall(short_s)) / (long_s - short_s).

    A warm-up run comes first (numba compiled, meshes reduced), then the two runs, in one process.

    Returns
    -------
    dict
        ``marginal_s_per_s``, ``wall_short_s``, ``wall_long_s``, ``run_in_s`` and the time step.
    """
    from rackfem.simulation.run import run_two_stage

    sc = _train_scenario(wheelsets, pinion, extra)
    run_two_stage(sc, speed_m_per_s, warmup_s)
    walls, cpus, run_ins = [], [], []
    for d in (short_s, long_s):
        t0, c0 = time.perf_counter(), time.process_time()
        r = run_two_stage(sc, speed_m_per_s, d)
        walls.append(time.perf_counter() - t0)
        cpus.append(time.process_time() - c0)
        run_ins.append(r.attrs["run_in_s"])
    return {"marginal_s_per_s": (walls[1] - walls[0]) / (long_s - short_s), "wall_short_s": walls[0],
            "wall_long_s": walls[1], "marginal_cpu_s_per_s": (cpus[1] - cpus[0]) / (long_s - short_s),
            "run_in_s": run_ins, "time_step_s": sc.solver.time_step_s, "newton_iterations": r.attrs["newton_iterations"]}


def _fixed_cost_child(spec_json: str) -> None:
    """Child of :func:`fixed_cost`: build, stage 1, start stage 2, print the wall-clock times (JSON).

    The times (``time.time()``) after the imports, after ``build_system``, after stage 1 and at the
    first step of stage 2 (``start_running`` done) let the parent split the fixed cost.
    """
    spec = json.loads(spec_json)
    from rackfem.simulation import run as run_mod
    from rackfem.simulation.system import build_system

    t_imported = time.time()
    sc = _train_scenario(spec["wheelsets"], spec["pinion"], spec.get("extra"))
    v = spec["speed_m_per_s"]
    system = build_system(sc, v)
    t_built = time.time()
    t1, residual, _ = run_mod.equilibrate(system, sc)
    t_stage1 = time.time()
    system.start_running(v, t1)
    # the child process reports to its parent on standard output (one JSON line)
    sys.stdout.write(json.dumps({"t_imported": t_imported, "t_built": t_built, "t_stage1": t_stage1, "t_stage2": time.time(),
                                 "cpu_s": time.process_time(), "stage1_method": system.stage1_method,
                                 "residual": residual, "stage1_simulated_s": t1}) + "\n")


def fixed_cost(wheelsets: str = "rigid", pinion: str = "rigid", speed_m_per_s: float = 30.0 / 3.6, extra: dict | None = None) -> dict:
    """Fixed cost of a run: wall from the start of a fresh Python process to the first step of stage 2.

    A warm-up process runs first (numba caches, reduced meshes on disk), then the timed one.

    Returns
    -------
    dict
        ``fixed_s`` (wall), ``fixed_cpu_s`` (the child's CPU time), ``stage1_method``, ``residual``, and
        the wall split ``startup_s`` (interpreter start and imports: Exudyn, numba kernels from their
        cache), ``build_s`` (:func:`~rackfem.simulation.system.build_system`: track, vehicle, excitation,
        ``Assemble``), ``stage1_s`` (:func:`~rackfem.simulation.run.equilibrate`) and ``stage2_start_s``
        (``start_running``), with ``stage1_simulated_s`` (the simulated time stage 1 took).
    """
    spec = json.dumps({"wheelsets": wheelsets, "pinion": pinion, "speed_m_per_s": speed_m_per_s, "extra": extra or {}})
    code = f"from rackfem.campaigns.bench import _fixed_cost_child; _fixed_cost_child({spec!r})"
    env = dict(os.environ)
    out = None
    for _ in range(2):  # warm-up, then timed
        t0 = time.time()
        proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env, timeout=900)
        if proc.returncode != 0:
            raise RuntimeError(f"fixed-cost child failed: {proc.stderr.strip().splitlines()[-1:]}")
        out = json.loads(proc.stdout.strip().splitlines()[-1])
    return {"fixed_s": out["t_stage2"] - t0, "fixed_cpu_s": out["cpu_s"], "stage1_method": out["stage1_method"],
            "residual": out["residual"], "startup_s": out["t_imported"] - t0, "build_s": out["t_built"] - out["t_imported"],
            "stage1_s": out["t_stage1"] - out["t_built"], "stage2_start_s": out["t_stage2"] - out["t_stage1"],
            "stage1_simulated_s": out["stage1_simulated_s"]}


def format_fixed_cost(label: str, fc: dict) -> str:
    """One line: the fixed cost of a run and its parts (:func:`fixed_cost`)."""
    return (f"  {label:40s} fixed {fc['fixed_s']:5.2f} s wall ({fc['fixed_cpu_s']:.2f} s CPU): start-up and imports "
            f"{fc['startup_s']:.2f} s, build {fc['build_s']:.2f} s, stage 1 {fc['stage1_s']:.2f} s "
            f"({fc['stage1_method']}, {fc['stage1_simulated_s']:.2f} s simulated), start of stage 2 "
            f"{fc['stage2_start_s']:.2f} s; load {os.getloadavg()[0]:.2f}")


LINEARISED_BENCH_STEP_S = 2.0e-4  # the linearised coupling at twice the staggered step


def coupling_schemes() -> tuple[str, ...]:
    """The values of ``solver.coupling`` (the schemes compared back to back)."""
    from rackfem.scenario.parameters import SolverParameters
    import dataclasses

    for f in dataclasses.fields(SolverParameters):
        if f.name == "coupling":
            return tuple(f.metadata.get("choices", ("staggered",)))
    return ("staggered",)


def contact_predictors() -> tuple[str, ...]:
    """The values of ``solver.contact_predictor`` (the staggered scheme's predictors, compared back to back)."""
    from rackfem.scenario.parameters import SolverParameters
    import dataclasses

    for f in dataclasses.fields(SolverParameters):
        if f.name == "contact_predictor":
            return tuple(f.metadata.get("choices", ("half_step",)))
    return ("half_step",)


# the staggered force of a step: k (x + theta h v + phi h^2 a) + c v (solver.contact_predictor)
STAGGERED_PREDICTORS = {"half_step": (0.5, 0.0), "taylor": (1.0, 0.5)}


def staggered_amplification(omega_h: float, zeta: float, predictor: str, rho: float = 0.8) -> np.ndarray:
    """One-step matrix of the state (x, v, a_alg, a) of a unit mass with h = 1 under generalized-alpha
    (Arnold-Bruls form, Exudyn's ``GeneralizedAlpha``), the spring-damper force of the step evaluated
    at its start with the predictor of ``solver.contact_predictor`` (docs/performance.md, "Contact predictor")."""
    theta, phi = STAGGERED_PREDICTORS[predictor]
    am = (2.0 * rho - 1.0) / (rho + 1.0)
    af = rho / (rho + 1.0)
    g = 0.5 + af - am
    b = 0.25 * (g + 0.5) ** 2
    k, c = omega_h ** 2, 2.0 * zeta * omega_h
    A = np.zeros((4, 4))
    B = np.zeros((4, 4))
    A[0] = [0, 0, 0, 1.0]                       # a_{n+1} = force of the step (from the state n)
    B[0] = [-k, -k * theta - c, 0.0, -k * phi]
    A[1] = [1, 0, -b, 0]                        # x_{n+1} = x + v + (1/2 - b) a_alg + b a_alg_{n+1}
    B[1] = [1, 1, 0.5 - b, 0]
    A[2] = [0, 1, -g, 0]                        # v_{n+1} = v + (1 - g) a_alg + g a_alg_{n+1}
    B[2] = [0, 1, 1 - g, 0]
    A[3] = [0, 0, 1 - am, -(1 - af)]            # (1 - am) a_alg_{n+1} + am a_alg = (1 - af) a_{n+1} + af a
    B[3] = [0, 0, -am, af]
    return np.linalg.solve(A, B)


def staggered_discrete_mode(omega_h: float, zeta: float, predictor: str, rho: float = 0.8) -> tuple[float, float]:
    """Damping ratio and frequency / omega of the discrete oscillation."""
    ev = np.linalg.eigvals(staggered_amplification(omega_h, zeta, predictor, rho))
    osc = [e for e in ev if abs(e.imag) > 1e-12]
    lam = min(osc, key=lambda e: abs(abs(np.log(e + 0j).imag) / omega_h - 1.0))
    s = np.log(lam + 0j)
    return float(-s.real / abs(s)), float(abs(s.imag) / omega_h)


def staggered_exudyn_mode(omega_h: float, zeta: float, predictor: str, rho: float = 0.8, h: float = 1e-4) -> float:
    """Damping ratio measured on an Exudyn Mass1D with the force set in a pre-step (log decrement)."""
    import exudyn as exu
    from exudyn.utilities import LoadCoordinate, Mass1D, MarkerNodeCoordinate, Node1D

    theta, phi = STAGGERED_PREDICTORS[predictor]
    sc = exu.SystemContainer()
    mbs = sc.AddSystem()
    w = omega_h / h
    k, c = w * w, 2.0 * zeta * w
    n = mbs.AddNode(Node1D(referenceCoordinates=[0.0], initialCoordinates=[1e-3], initialVelocities=[0.0]))
    mbs.AddObject(Mass1D(nodeNumber=n, mass=1.0))
    load = mbs.AddLoad(LoadCoordinate(markerNumber=mbs.AddMarker(MarkerNodeCoordinate(nodeNumber=n, coordinate=0)), load=0.0))
    xs = []

    def pre_step(mbs_, t):
        sd = mbs_.systemData
        x, v, a = sd.GetODE2Coordinates()[0], sd.GetODE2Coordinates_t()[0], sd.GetODE2Coordinates_tt()[0]
        mbs_.SetLoadParameter(load, "load", -k * (x + theta * h * v + phi * h * h * a) - c * v)
        xs.append(x)
        return True

    mbs.SetPreStepUserFunction(pre_step)
    mbs.Assemble()
    s = exu.SimulationSettings()
    ti = s.timeIntegration
    steps = int(round(30 * 2 * math.pi / w / h))
    ti.numberOfSteps, ti.endTime = steps, steps * h
    ti.generalizedAlpha.spectralRadius = rho
    ti.generalizedAlpha.computeInitialAccelerations = True
    ti.verboseMode = 0
    s.solution.file.write = False
    mbs.SolveDynamic(s)
    x = np.array(xs)
    peaks = [i for i in range(1, len(x) - 1) if x[i] > 0 and x[i] > x[i - 1] and x[i] >= x[i + 1]]
    p0, p1 = peaks[2], peaks[-2]
    dec = math.log(abs(x[p0] / x[p1])) / (len(peaks) - 4)
    return dec / math.sqrt(4 * math.pi ** 2 + dec ** 2)
