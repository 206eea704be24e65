"""Every scenario parameter is read by model code: a parameter nothing reads is a silent no-op.

Method (dynamic, not grep). While the model is built and run, every attribute read on the
parameter dataclasses is recorded, together with the first calling frame outside the scenario
package. A read counts as a use when that frame is a rackfem module; reads from the loader
(validation, provenance, serialisation), from ``Scenario.items`` and ``__post_init__``
(checks and TOML output), from ``dataclasses`` (``replace``, ``__eq__``) and from this test do
not count. Properties of the parameter classes (``gradient_rad``, ``total_mass_kg``) are
followed to their caller (through the recording hook itself, which a property read passes). Grep would count a name in a docstring, a comment, a string or a
validation check as a use; recording the reads of the running model does not.

Exercised (about 5 s): a short two-stage run of the default design (45 m ring track with its
segmented rack bar, traction rods, Maxwell secondary dampers, the pinion on a wheelset with its
drive line, static stage 1 with its dynamic settle and the run-in detection; rigid bodies, conical
tread, all excitations on: random track spectrum, rail and wheel roughness, wheel flat, polygon,
rack pitch errors and joints), the excitation built from
measured CSV profiles, the Timoshenko track, the contact built with the S1002 and the measured-profile tables, the
sweep expansion, the OTPA / comfort analysis of the run (``rackfem.campaigns.otpa_study.analyse``) and its
rack safety indices (``rackfem.analysis.rack_safety``). The alignment keys of ``[track]``
(``alignment``, ``alignment_file``, ``min_curve_radius_m``, ``max_cant_m``, ``rail_centre_distance_m``) are read by
``rackfem.track.alignment`` when a scenario loads (a validation outside the scenario package, so it counts here):
the alignment is validated and evaluated, not yet simulated.
Two groups are not run here because they cost minutes: the flexible-body parameters (mesh
generation and Craig-Bampton reduction) and the speeds and the seed of a full study campaign. For them
:data:`READ_ELSEWHERE` names the function that reads each one, and the test checks that the
function's source reads it (the static fallback, limited to these names).
"""

from __future__ import annotations

import dataclasses
import inspect
import sys
from pathlib import Path

import numpy as np
import pytest

from rackfem.scenario import SECTIONS, apply_overrides, default_scenario

ROOT = Path(__file__).resolve().parents[2]
PACKAGE = ROOT / "rackfem"
SCENARIO_PACKAGE = PACKAGE / "scenario"
DATA = Path(__file__).resolve().parents[1] / "data" / "mbench"


def _read_elsewhere() -> dict[str, object]:
    from rackfem.campaigns import otpa_study as study
    from rackfem.flex import modal_body

    return {
        "flex.mesh_level": modal_body.build_modal_wheelsets,
        "flex.wheelset_mesh_file": modal_body.build_modal_wheelsets,
        "flex.eigenmodes": modal_body.build_modal_wheelsets,
        "flex.cutoff_hz": modal_body.build_modal_wheelsets,
        "flex.journal_coupling": modal_body.build_modal_wheelsets,
        "flex.elastic_creepage": modal_body.build_modal_wheelsets,
        "flex.pinion_cutoff_hz": modal_body.build_modal_pinion,
        "study.training_speeds_kmh": study.run_study,
        "study.validation_speeds_kmh": study.run_study,
        "study.seed": study.run_study,  # the campaign draws each run's irregularity.seed from it (run_seed)
    }


#: Parameters whose reading path is too costly for this test: dotted key -> reading function.
READ_ELSEWHERE = ("flex.mesh_level", "flex.wheelset_mesh_file", "flex.eigenmodes", "flex.cutoff_hz",
                  "flex.journal_coupling", "flex.elastic_creepage",
                  "flex.pinion_cutoff_hz", "study.training_speeds_kmh", "study.validation_speeds_kmh",
                  "study.seed")

_NOT_A_USE = {"items", "__post_init__", "__eq__", "__repr__", "__hash__", "__init__", "__replace__"}


def _is_use() -> bool:
    """Whether the current parameter read comes from model code (see the module docstring)."""
    frame = sys._getframe(2)
    while frame is not None:
        path = frame.f_code.co_filename
        if path.startswith("<") or path == dataclasses.__file__:
            return False
        if path == __file__ and frame.f_code.co_name == "getattribute":
            frame = frame.f_back  # a property reached through the recording hook: ask the property's caller
            continue
        p = Path(path)
        if p.is_relative_to(SCENARIO_PACKAGE):
            if p.name != "parameters.py" or frame.f_code.co_name in _NOT_A_USE:
                return False
            frame = frame.f_back  # a property or helper of a parameter class: ask its caller
            continue
        return p.is_relative_to(PACKAGE)
    return False


@pytest.fixture
def recorded_reads(monkeypatch):
    seen: set[str] = set()
    for section, cls in SECTIONS.items():
        names = frozenset(f.name for f in dataclasses.fields(cls))

        def getattribute(self, name, _section=section, _names=names):
            if name in _names and _is_use():
                seen.add(f"{_section}.{name}")
            return object.__getattribute__(self, name)

        monkeypatch.setattr(cls, "__getattribute__", getattribute)
    return seen


def _exercise(tmp_path: Path) -> None:
    from rackfem.analysis.rack_safety import rack_safety_indices
    from rackfem.excitation.builder import build_excitation
    from rackfem.contact.force_law import WheelRailContact
    from rackfem.simulation.system import static_wheel_load_n
    from rackfem.simulation.run import run_two_stage
    from rackfem.campaigns.otpa_study import analyse
    from rackfem.campaigns.sweep import sweep_points
    from rackfem.track.fe_model import build_track_model

    base = default_scenario()
    excited = apply_overrides(base, {
        "solver": {"equilibrium_duration_s": 0.04, "equilibrium_residual_tolerance": 0.5, "run_in_s": 0.005},
        "study": {"frequency_resolution_hz": 50.0, "band_low_hz": 150.0, "duration_s": 0.07},
        "irregularity": {"track_spectrum": "fra4", "scale": 0.5, "seed": 3, "wheel_flat_wheel": 1, "wheel_flat_length_m": 0.03,
                         "polygon_wheel": 2, "polygon_order": 3, "polygon_amplitude_m": 1e-5, "rack_pitch_error_std_m": 1e-5,
                         "rack_joint_spacing_m": 3.0, "rack_joint_step_m": 1e-4},
    }, "test")
    result = run_two_stage(excited, 20.0 / 3.6, duration_s=0.07)
    assert np.all(np.isfinite(result["wheel_1_normal_force"]))
    analyse([result, result], [result], excited, tmp_path)
    rack_safety_indices(result, excited)  # post-processing of a result: reads the [safety] section
    sweep_points(excited)
    from rackfem.vehicle.topology import VehicleTopology
    VehicleTopology.from_scenario(apply_overrides(base, {"vehicle": {"pinion_mount": "bogie"}}, "test"))  # the bogie mount's pinion position
    from rackfem.simulation.coupling import DriveSchedule
    from rackfem.simulation.drive import build_drive

    build_drive(apply_overrides(base, {"drive": {"mode": "speed_control"}}, "test"), DriveSchedule(0.0, 5.0, 0.35, 0.0), 1e-4)
    from rackfem.gear.mesh_force import PinionRackMesh
    from rackfem.simulation.rack_entry import build_rack_entry, entry_drive
    from rackfem.vehicle.topology import VehicleTopology as _Topology

    entry = apply_overrides(base, {"rack_entry": {"enabled": True}}, "test")  # the rack entry's model (built, not run: slow tier)
    build_rack_entry(entry, type("V", (), {"topology": _Topology.from_scenario(entry)})(),
                     PinionRackMesh.from_parameters(entry.rack, entry.vehicle), entry_drive(entry, 5.0, 0.35).schedule)

    csv = tmp_path / "profile.csv"
    x = np.linspace(0.0, 80.0, 801)
    np.savetxt(csv, np.column_stack([x, 1e-4 * np.sin(x)]), delimiter=",")
    build_excitation(apply_overrides(base, {"irregularity": {"vertical_csv": str(csv), "alignment_csv": str(csv)}}, "test"))

    build_track_model(apply_overrides(base, {"track": {"beam_theory": "timoshenko", "element_length_m": 0.15}}, "test").track)
    for s in (apply_overrides(base, {"contact": {"profile": "s1002"}}, "test"), apply_overrides(base, {"contact": {
            "profile": "measured", "wheel_profile_file": str(DATA / "MBench_S1002_v3.prw"),
            "rail_profile_file": str(DATA / "MBench_UIC60_v3.prr"), "rail_inclination": float("inf")}}, "test")):
        WheelRailContact.from_parameters(s.contact, rail_half_distance_m=0.535, time_step_s=s.solver.time_step_s,
                                         static_wheel_load_n=static_wheel_load_n(s), gauge_m=s.track.gauge_m)


def test_every_scenario_parameter_is_read_by_the_model(recorded_reads, tmp_path):
    _exercise(tmp_path)
    every = {f"{s}.{f.name}" for s, cls in SECTIONS.items() for f in dataclasses.fields(cls)}
    elsewhere = _read_elsewhere()
    assert set(elsewhere) == set(READ_ELSEWHERE)
    for dotted, func in elsewhere.items():
        assert f".{dotted.split('.')[1]}" in inspect.getsource(func), f"{func.__qualname__} does not read {dotted}"
    unread = sorted(every - recorded_reads - set(READ_ELSEWHERE))
    assert not unread, f"scenario parameters no model code reads: {unread}"
