"""Cost of contact forces inside Exudyn's Newton iteration (``ObjectGenericODE2`` user functions).

``python benchmarks/implicit_user_function.py [--duration 0.05] [--steps 1e-4,2e-4,3e-4]``

A representative system for the route "contact forces in the implicit step": the default track
(45 m ring, its ``ObjectGenericODE2`` blocks, as in a run) and 9 contact points moving along it at
30 km/h, 8 wheels on the rails (4 axles) and a pinion on the rack. Each point is a 600 kg vertical
mass (the unsprung mass per wheel of the default, the ``contact_damping_ns_per_m`` note of
``rackfem/data/ziyang.toml``) loaded by a constant 54 kN (the static wheel load Q0) and held by a
Hertz spring with Hunt-Crossley damping, ``N = C_H d^1.5 (1 + alpha d_dot)``, ``C_H`` from a
tangent stiffness of 1.1e9 N/m at Q0 and ``alpha`` = 1.02 s/m (the default's values). The gap of
point i is ``d_i = d0 + w(x_i(t)) - z_i`` with ``w`` the rail (rack) deflection interpolated by the
track's shape functions at the moving position ``x_i(t) = x0_i + v t``. The masses start at rest
on the gap d0 over the track's own static deflection, so the measured interval holds their settling
transient (a few kN, like the load changes of a rough track).

The contact forces are one more ``ObjectGenericODE2`` whose ``forceUserFunction`` (the forces) and
``jacobianUserFunction`` (``k g g^T``, ``c g g^T`` as sparse triplets) are called by Exudyn inside
every Newton iteration. A ``GenericODE2`` has a fixed coordinate list, while the rail coordinates a
moving contact touches change every few steps; two layouts:

* ``window``: the object spans the 9 masses and only the track stations the points pass in the
  measured interval (valid for this short run only: the lower bound of the cost);
* ``full``: the object spans the 9 masses and every track station (what a whole run needs).

Per case printed: Newton iterations and Jacobian updates per step, ms per step (wall), the calls of
the two user functions per step and their time inside Python. Full-Newton runs (a Jacobian, hence
an assembly and a sparse factorisation of the whole system, in every iteration) give the cost of a
Jacobian update: (wall of full Newton - wall of modified Newton) / (their difference in Jacobian
updates), printed at the end; it slightly underestimates, since the modified runs take more
iterations. An ``empty`` force function (returns a preallocated zero vector) and the ``none``
baseline (the track and the 9 loaded masses without the contact object) give the per-step cost of
the object and of the C++/Python hand-over itself. The machine's load average is printed.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import time

import numpy as np

from rackfem._numba import njit_cached

SPEED_M_PER_S = 30.0 / 3.6
MASS_KG = 600.0                  # unsprung mass per wheel
STATIC_LOAD_N = 54.0e3           # Q0 = M g cos(theta) / 8 of the default
TANGENT_STIFFNESS_N_PER_M = 1.1e9  # Hertz tangent stiffness at Q0
ALPHA_S_PER_M = 1.02             # Hunt-Crossley, 5.5e4 N s/m / Q0
DELTA0_M = 1.5 * STATIC_LOAD_N / TANGENT_STIFFNESS_N_PER_M
C_HERTZ = STATIC_LOAD_N / DELTA0_M ** 1.5
AXLES_X_M = (5.0, 7.2, 15.0, 17.2)   # two bogies, 2.2 m wheelbase
PINION_X_M = 6.1


@njit_cached
def _contact_force(q, qd, zi, loc, wt, d0, c_h, alpha, f, k, c):
    """Forces ``f`` (local), and the tangent stiffness ``k`` / damping ``c`` of each point."""
    f[:] = 0.0
    for i in range(zi.shape[0]):
        w = 0.0
        wd = 0.0
        for j in range(loc.shape[1]):
            w += wt[i, j] * q[loc[i, j]]
            wd += wt[i, j] * qd[loc[i, j]]
        d = d0 + w - q[zi[i]]
        dd = wd - qd[zi[i]]
        if d > 0.0:
            s = math.sqrt(d)
            damp = 1.0 + alpha * dd
            if damp < 0.0:
                damp = 0.0
            n = c_h * d * s * damp
            k[i] = 1.5 * c_h * s * damp
            c[i] = c_h * d * s * alpha if damp > 0.0 else 0.0
        else:
            n = 0.0
            k[i] = 0.0
            c[i] = 0.0
        f[zi[i]] += n
        for j in range(loc.shape[1]):
            f[loc[i, j]] -= n * wt[i, j]


@njit_cached
def _jacobian_triplets(zi, loc, wt, k, c, f_q, f_qt, out):
    """Sparse triplets (row, col, value) of ``f_q k g g^T + f_qt c g g^T``, g = d gap / d coordinates; returns the count."""
    n_ent = loc.shape[1] + 1
    m = 0
    idx = np.empty(n_ent, dtype=np.int64)
    g = np.empty(n_ent)
    for i in range(zi.shape[0]):
        s = f_q * k[i] + f_qt * c[i]
        if s == 0.0:
            continue
        idx[0] = zi[i]
        g[0] = -1.0
        for j in range(loc.shape[1]):
            idx[j + 1] = loc[i, j]
            g[j + 1] = wt[i, j]
        for a in range(n_ent):
            for b in range(n_ent):
                v = s * g[a] * g[b]
                if v != 0.0:
                    out[m, 0] = idx[a]
                    out[m, 1] = idx[b]
                    out[m, 2] = v
                    m += 1
    return m


def build(layout: str, duration_s: float, empty_force: bool = False):
    """Track, 9 masses and the contact object (none for ``layout = "none"``); returns (mbs, counters, None)."""
    import exudyn as exu
    from exudyn.itemInterface import NodeGenericODE2, ObjectGenericODE2, VObjectGenericODE2

    from rackfem.scenario import default_scenario
    from rackfem.track import add_track_to_mbs, build_track_model
    from rackfem.track.fe_model import LEFT_RAIL, RACK, RIGHT_RAIL

    model = build_track_model(default_scenario().track)
    sc = exu.SystemContainer()
    mbs = sc.AddSystem()
    track = add_track_to_mbs(mbs, model)
    x0 = np.array([x for x in AXLES_X_M for _ in range(2)] + [PINION_X_M])
    beams = np.array([LEFT_RAIL, RIGHT_RAIL] * len(AXLES_X_M) + [RACK])
    n_pts = len(x0)
    mass_node = mbs.AddNode(NodeGenericODE2(numberOfODE2Coordinates=n_pts, referenceCoordinates=[0.0] * n_pts,
                                            initialCoordinates=[0.0] * n_pts, initialCoordinates_t=[0.0] * n_pts))
    mbs.AddObject(ObjectGenericODE2(nodeNumbers=[mass_node], massMatrix=np.eye(n_pts) * MASS_KG,
                                    forceVector=[-STATIC_LOAD_N] * n_pts, visualization=VObjectGenericODE2(show=False)))
    # stations the contacts can touch
    offsets = model.station_dof_offsets
    if layout in ("full", "none"):
        stations = np.arange(model.n_stations)
    else:
        xs = np.concatenate([x0, x0 + SPEED_M_PER_S * duration_s])
        sf = model.shape_functions(np.concatenate([beams, beams]), xs)
        used = np.unique(sf.dofs.ravel())
        st_of_dof = np.searchsorted(offsets, used, side="right") - 1
        stations = np.arange(st_of_dof.min(), st_of_dof.max() + 1)
    local_of_dof = -np.ones(model.n_dofs, dtype=np.int64)
    pos = n_pts
    for s in stations:
        a, b = int(offsets[s]), int(offsets[s + 1])
        local_of_dof[a:b] = np.arange(pos, pos + b - a)
        pos += b - a
    n = pos
    zi = np.arange(n_pts, dtype=np.int64)
    ctr = {"force_calls": 0, "force_s": 0.0, "jac_calls": 0, "jac_s": 0.0, "n_local": n, "stations": len(stations),
           "weights_s": 0.0}
    f = np.zeros(n)
    k = np.zeros(n_pts)
    c = np.zeros(n_pts)
    trip = np.zeros((n_pts * 81, 3))
    cache = {"t": None}
    d0 = DELTA0_M

    def weights(t):
        if cache["t"] != t:
            t0 = time.perf_counter()
            sf = model.shape_functions(beams, x0 + SPEED_M_PER_S * t)
            cache["loc"] = np.ascontiguousarray(local_of_dof[sf.dofs])
            cache["wt"] = np.ascontiguousarray(sf.w_weights)
            cache["t"] = t
            ctr["weights_s"] += time.perf_counter() - t0
        return cache["loc"], cache["wt"]

    zero = np.zeros(n)

    def uf_force(mbs_, t, item, q, q_t):
        t0 = time.perf_counter()
        ctr["q_type"] = type(q).__name__
        if empty_force:
            out = zero
        else:
            loc, wt = weights(t)
            _contact_force(np.asarray(q), np.asarray(q_t), zi, loc, wt, d0, C_HERTZ, ALPHA_S_PER_M, f, k, c)
            out = f
        ctr["force_calls"] += 1
        ctr["force_s"] += time.perf_counter() - t0
        return out

    def uf_jac(mbs_, t, item, q, q_t, f_q, f_qt):
        t0 = time.perf_counter()
        if empty_force:
            ctr["jac_calls"] += 1
            ctr["jac_s"] += time.perf_counter() - t0
            return empty()
        loc, wt = weights(t)
        _contact_force(np.asarray(q), np.asarray(q_t), zi, loc, wt, d0, C_HERTZ, ALPHA_S_PER_M, f, k, c)
        m = _jacobian_triplets(zi, loc, wt, k, c, f_q, f_qt, trip)
        mc = exu.MatrixContainer()
        mc.SetWithSparseMatrix(trip[:m], n, n, useDenseMatrix=False)
        ctr["jac_calls"] += 1
        ctr["jac_s"] += time.perf_counter() - t0
        return mc

    def empty():
        mc = exu.MatrixContainer()
        mc.Initialize(n, n, useDenseMatrix=False)
        return mc

    nodes = [mass_node] + [track.node_numbers[s] for s in stations]
    if layout == "none":  # baseline: the track and the 9 loaded masses, no contact object
        mbs.Assemble()
        return mbs, ctr, None
    mbs.AddObject(ObjectGenericODE2(nodeNumbers=nodes, massMatrix=empty(), stiffnessMatrix=empty(), dampingMatrix=empty(),
                                    forceUserFunction=uf_force, jacobianUserFunction=uf_jac,
                                    visualization=VObjectGenericODE2(show=False)))
    mbs.Assemble()
    # compile / load the kernels before timing
    loc, wt = weights(0.0)
    _contact_force(np.zeros(n), np.zeros(n), zi, loc, wt, d0, C_HERTZ, ALPHA_S_PER_M, f, k, c)
    _jacobian_triplets(zi, loc, wt, k, c, 1.0, 0.0, trip)
    return mbs, ctr, None


def run_case(layout: str, h: float, duration_s: float, newton: str = "modified", empty_force: bool = False) -> dict:
    """Solve ``duration_s`` at step ``h``; iterations, Jacobians, timers, user-function counts."""
    import exudyn as exu

    from rackfem.scenario import default_scenario

    sol = default_scenario().solver
    mbs, ctr, _ = build(layout, duration_s, empty_force)
    sims = exu.SimulationSettings()
    ti = sims.timeIntegration
    ti.endTime = duration_s
    ti.numberOfSteps = int(round(duration_s / h))
    ti.verboseMode = 0
    ti.newton.useModifiedNewton = newton == "modified"
    ti.newton.relativeTolerance = sol.newton_relative_tolerance
    ti.newton.absoluteTolerance = 1e-6
    ti.generalizedAlpha.spectralRadius = sol.spectral_radius
    ti.generalizedAlpha.computeInitialAccelerations = True
    sims.linearSolver.solverType = exu.LinearSolverType.EigenSparse
    sims.solution.file.write = False
    solver = exu.MainSolverImplicitSecondOrder()
    ctr.update(force_calls=0, force_s=0.0, jac_calls=0, jac_s=0.0, weights_s=0.0)
    t0 = time.perf_counter()
    try:
        ok = bool(solver.SolveSystem(mbs, sims))
    except Exception as exc:  # Newton failure
        ok = False
        ctr["error"] = str(exc).splitlines()[0][:120]
    wall = time.perf_counter() - t0
    steps = ti.numberOfSteps
    z = np.array(mbs.systemData.GetODE2Coordinates())
    return {"layout": layout, "h": h, "newton": newton, "empty_force": empty_force, "ok": ok, "steps": steps,
            "wall_s": wall, "newton_it": int(solver.it.newtonStepsCount), "jacobians": int(solver.it.newtonJacobiCount),
            "finite": bool(np.all(np.isfinite(z))),
            "load": os.getloadavg()[0], **ctr}


def report(r: dict) -> str:
    n = r["steps"]
    ms = lambda s: 1e3 * s / n  # noqa: E731
    head = (f"{r['layout']:6s} h={r['h']:.0e} {r['newton']:8s}{' empty-UF' if r['empty_force'] else ''}: "
            f"ok={r['ok']} finite={r['finite']} n_local={r['n_local']} it/step {r['newton_it'] / n:.2f}, "
            f"Jacobians {r['jacobians']} in {n} steps, {ms(r['wall_s']):.3f} ms/step = {r['wall_s'] / (n * r['h']):.2f} s/s; "
            f"force UF {r['force_calls'] / n:.2f} calls/step {1e6 * r['force_s'] / max(r['force_calls'], 1):.1f} us/call "
            f"(of which shape functions {1e3 * r['weights_s'] / n:.3f} ms/step), "
            f"Jacobian UF {r['jac_calls']} calls {1e6 * r['jac_s'] / max(r['jac_calls'], 1):.0f} us/call; "
            f"q arrives as {r.get('q_type', '-')}; "
            f"load {r['load']:.2f}")
    if "error" in r:
        head += f"\n    error: {r['error']}"
    return head


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--duration", type=float, default=0.05)
    ap.add_argument("--steps", default="1e-4,2e-4,3e-4")
    ap.add_argument("--layouts", default="window,full")
    ap.add_argument("--full-newton-steps", default="1e-4", help="steps of the full-Newton runs (a Jacobian per iteration)")
    ap.add_argument("--json", default="")
    a = ap.parse_args(argv)
    out = []
    cases = [("none", 1e-4, "modified", False)]
    for layout in a.layouts.split(","):
        cases.append((layout, 1e-4, "modified", True))
        cases += [(layout, float(h), "modified", False) for h in a.steps.split(",")]
        cases += [(layout, float(h), "full", False) for h in a.full_newton_steps.split(",") if h]
    for layout, h, mode, empty in cases:
        r = run_case(layout, h, a.duration, mode, empty_force=empty)
        print(report(r), flush=True)
        out.append(r)
    for r in out:
        if r["newton"] != "full":
            continue
        m = next((x for x in out if x["layout"] == r["layout"] and x["h"] == r["h"] and x["newton"] == "modified"
                  and not x["empty_force"]), None)
        if m is not None and r["jacobians"] > m["jacobians"]:
            per = (r["wall_s"] - m["wall_s"]) / (r["jacobians"] - m["jacobians"])
            print(f"Jacobian update (system assembly + factorisation + Jacobian UF), {r['layout']} h={r['h']:.0e}: "
                  f"{1e3 * per:.2f} ms", flush=True)
    if a.json:
        with open(a.json, "w") as fh:
            json.dump(out, fh, indent=1)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
