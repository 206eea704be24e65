"""Linearised contact springs in the implicit system (solver.coupling = "linearised")."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.sparse as sp

from rackfem.errors import ScenarioError
from rackfem.scenario import apply_overrides, default_scenario
from rackfem.simulation.implicit import LinearisedContactSprings
from rackfem.simulation.system import build_system
from rackfem.simulation.statics import solve_static_equilibrium


# the configuration the linearised scheme models (rackfem.simulation.implicit.check_supported): the
# pinion on the bogie and the axially rigid rack; the default's realistic excitation stays on
SUPPORTED = {"vehicle": {"pinion_mount": "bogie"}, "track": {"rack_longitudinal_model": "rigid"}}


def _scenario(**solver):
    return apply_overrides(default_scenario(), {**SUPPORTED, "solver": {"coupling": "linearised", **solver}}, "test")


@pytest.fixture(scope="module")
def static_linearised():
    sc = _scenario()
    s = build_system(sc, 20.0 / 3.6)
    solve_static_equilibrium(s, sc)
    assert isinstance(s.springs, LinearisedContactSprings)
    return s, s.springs


def test_spring_matrix_is_the_contact_jacobian(static_linearised):
    """The spring matrix equals minus the Jacobian of the coupling's generalized contact and mesh
    forces (finite differences of ``coupling.evaluate``) on the vertical wheel coordinates, the
    rails' and the rack's vertical coordinates under the contacts and the pinion coordinates, to
    1 % (the Hertz tangent 1.5 F / delta cos^2(delta) per contact point is exact; 1 % covers the
    finite difference). Entries the linearisation leaves explicit (wheelset roll and pinion rotation
    columns, lateral components of the normal force) are not in the spring matrix and not compared.
    On the excited default track some wheels touch at tread and flange root together: a tangent
    without the contact angle (1.5 N / delta of the tread point) was 2 % off there."""
    s, springs = static_linearised
    c = s.coupling
    q = np.array(s.mbs.systemData.GetODE2Coordinates())
    qd = np.zeros_like(q)

    def gen(qq):
        fv, ft = c.evaluate(qq, qd, 0.0)
        return np.concatenate([fv, ft])

    f0 = gen(q)
    r1, c1, k1, _ = springs._wheel_triplets(c)
    r2, c2, k2, _, _, _ = springs._mesh_triplets(c, q, qd, 0.0)
    k = sp.csr_matrix((np.r_[k1, k2], (np.r_[r1, r2], np.r_[c1, c2])), shape=(springs.n, springs.n)).toarray()
    cols = sorted(set(np.r_[c1, c2].tolist()) - {6 * (3 + n) + 3 for n in range(4)} - {6 * 7 + 4})
    checked = 0
    for j in cols:
        qq = q.copy()
        qq[springs.global_index[j]] += 1e-9
        fd = -(gen(qq) - f0) / 1e-9
        big = np.abs(k[:, j]) > 1e-3 * np.abs(k[:, j]).max()
        np.testing.assert_allclose(k[big, j], fd[big], rtol=1e-2)
        checked += int(big.sum())
    assert checked > 100


def test_flexible_bodies_are_refused():
    sc = apply_overrides(default_scenario(), {**SUPPORTED, "solver": {"coupling": "linearised"},
                                              "flex": {"wheelsets": "flexible"}}, "t")
    with pytest.raises(ScenarioError, match="solver.coupling"):
        build_system(sc, 20.0 / 3.6)


@pytest.mark.parametrize("over, key", [({"vehicle": {"pinion_mount": "wheelset"}}, "vehicle.pinion_mount"),
                                       ({"track": {"rack_longitudinal_model": "segments"}}, "track.rack_longitudinal_model")],
                         ids=["pinion_on_wheelset", "rack_bars"])
def test_drive_line_and_rack_bars_are_refused(over, key):
    """The linearised mesh has neither the drive line's spin coordinate nor the rack bars: either
    configuration is a ScenarioError naming its key (the default has both)."""
    sc = apply_overrides(default_scenario(), {**SUPPORTED, **over, "solver": {"coupling": "linearised"}}, "t")
    with pytest.raises(ScenarioError, match=key.replace(".", r"\.")) as info:
        build_system(sc, 20.0 / 3.6)
    assert info.value.key == key
    with pytest.raises(ScenarioError, match="vehicle.pinion_mount"):
        build_system(apply_overrides(default_scenario(), {"solver": {"coupling": "linearised"}}, "t"), 20.0 / 3.6)


@pytest.mark.slow
@pytest.mark.xfail(reason="known failure, measured cause (the first-step divergence of earlier versions no longer "
                          "occurs): at h = 2e-4 s a 520 Hz oscillation of the wheel loads and "
                          "lateral forces grows from about 0.1 s into contact loss (recorded mean wheel loads 26 % high "
                          "after the run-in). It is the lateral creepage's rail-velocity lag (contact."
                          "rail_velocity_relaxation_length_m = 0.1 m: a spring G a b C22 / L acting explicitly on the "
                          "rail's small lateral mass, TrainTrackCoupling.relax_rail_velocity), which the linearised "
                          "springs leave explicit; its stability limit scales with h^2: stable with L = 0.4 m at 2e-4 s "
                          "(test below), growing with L = 0.2 m, and stable with friction 0.02. With L = 0.4 m in both "
                          "runs the means still differ: bogie 1 (the pinion's) +1.1 to +4.5 %, bogie 2 within 0.4 %, "
                          "with twice the step-to-step scatter; the recorded wheel-load sum plus the mesh's vertical force "
                          "is then 5 kN (1.2 %) above the weight balance of the staggered run, consistent with the "
                          "recorded force (the exact law at the state) exceeding the applied one (its linearisation "
                          "from the start of the step) by the Hertz law's convexity (not verified further)",
                   strict=True)
def test_linearised_runs_at_twice_the_step_with_the_same_wheel_loads():
    """At h = 2e-4 s (where the staggered scheme's stage 1 did not settle) the linearised scheme runs;
    mean wheel loads within 0.5 % of the staggered scheme at 1e-4 s (the project's convergence
    tolerance). The mesh-force RMS is not asserted: it differs by 14 % (docs/performance.md)."""
    from rackfem.simulation.run import run_two_stage

    ref = run_two_stage(apply_overrides(default_scenario(), SUPPORTED, "t"), 20.0 / 3.6, 0.4)
    lin = run_two_stage(_scenario(time_step_s=2e-4), 20.0 / 3.6, 0.4)
    for r in (ref, lin):
        r.keep = r.time >= r.attrs["run_in_s"]
    for k in range(1, 9):
        name = f"wheel_{k}_normal_force"
        assert lin[name][lin.keep].mean() == pytest.approx(ref[name][ref.keep].mean(), rel=0.005)



def _wheel_load_growth(lag_length_m: float) -> np.ndarray:
    """Growth of each wheel load's high-frequency part over a 0.35 s run of the linearised scheme at
    h = 2e-4 s (no run-in skipped): its standard deviation around a 5 ms moving mean in the last 50 ms
    over that in the first 50 ms."""
    from rackfem.simulation.run import run_two_stage

    sc = apply_overrides(_scenario(time_step_s=2e-4, run_in_s=0.0),
                         {"contact": {"rail_velocity_relaxation_length_m": lag_length_m}}, "t")
    r = run_two_stage(sc, 20.0 / 3.6, 0.35)
    first, last = r.time < 0.05, r.time >= r.time[-1] - 0.05
    growth = []
    for k in range(1, 9):
        f = r[f"wheel_{k}_normal_force"]
        hp = f - np.convolve(f, np.ones(25) / 25, "same")
        growth.append(hp[last][:-30].std() / hp[first][30:].std())
    return np.array(growth)


@pytest.mark.slow
def test_rail_velocity_lag_drives_the_instability_at_twice_the_step():
    """The measured cause of the known failure above. The lateral creepage's rail-velocity lag is a
    spring ``G a b C22 / L`` acting explicitly on the rail's small lateral mass
    (``TrainTrackCoupling.relax_rail_velocity``: L = 0.1 m is stable at 1e-4 s), so its stable length
    scales with h^2. At h = 2e-4 s, with the default L = 0.1 m the wheel loads' high-frequency part
    (520 Hz) grows exponentially (measured: 8.3-41 times in 0.3 s on the 8 wheels, median 16), with
    L = 0.1 m (2e-4 / 1e-4)^2 = 0.4 m it stays at its excited level (measured: 0.77-1.49 times).
    Thresholds between the two: a median growth above 5 for the default L, below 3 on every wheel for
    the scaled one."""
    assert np.median(_wheel_load_growth(0.1)) > 5.0
    assert np.max(_wheel_load_growth(0.4)) < 3.0
