"""Reading, validating and writing scenario TOML files.

A scenario file has the sections of :data:`~rackfem.scenario.parameters.SECTIONS`; every key is
optional and overrides the Ziyang default. A top-level ``base = "other.toml"`` starts from
another scenario file (relative to this one) instead of the bundled default; ``base = "paper"``
(a name without a path or suffix) starts from a bundled parameter set, ``rackfem/data/paper.toml``:
the paper's literal values where the realistic default differs (:data:`BUNDLED_SETS`).
"""

from __future__ import annotations

import dataclasses
import difflib
import math
import tomllib
from importlib import resources
from pathlib import Path
from typing import Any

from rackfem.errors import ScenarioError
from rackfem.scenario.parameters import SECTIONS, Scenario

TOP_LEVEL_KEYS = ("name", "description", "base")


def default_scenario() -> Scenario:
    """The bundled default scenario (Ziyang rack test line)."""
    return load_scenario(bundled_scenario_path())


#: Named parameter sets bundled in ``rackfem/data``: name -> what it holds.
BUNDLED_SETS = {
    "ziyang": "the realistic default (every parameter's documented default)",
    "paper": "the paper's literal Table 3-5 values where the realistic default differs",
}


def bundled_scenario_path(name: str = "ziyang") -> Path:
    """Path of a bundled scenario file: the default ``ziyang.toml`` or a set of :data:`BUNDLED_SETS`."""
    if name not in BUNDLED_SETS:
        raise ScenarioError(f"unknown bundled parameter set '{name}'{_suggest(name, BUNDLED_SETS)}; "
                            f"expected one of {', '.join(BUNDLED_SETS)}", key="base")
    return Path(str(resources.files("rackfem") / "data" / f"{name}.toml"))


def _is_set_name(text: str) -> bool:
    return "/" not in text and "\\" not in text and not text.lower().endswith(".toml")


def _suggest(key: str, options) -> str:
    close = difflib.get_close_matches(key, list(options), n=1, cutoff=0.6)
    return f" (did you mean '{close[0]}'?)" if close else ""


def _check_value(value: Any, f: dataclasses.Field, file: str, dotted: str) -> Any:
    meta = f.metadata
    default = f.default if f.default is not dataclasses.MISSING else f.default_factory()
    unit = f" {meta['unit']}" if meta["unit"] not in ("", "-") else ""
    if isinstance(default, bool):
        if not isinstance(value, bool):
            raise ScenarioError(f"expected true or false, got {value!r}", file, dotted)
        return value
    if isinstance(default, str):
        if not isinstance(value, str):
            raise ScenarioError(f"expected a text value, got {value!r}", file, dotted)
        if meta["choices"] and value not in meta["choices"]:
            if value in meta.get("renamed", {}):
                raise ScenarioError(f"'{value}' was renamed '{meta['renamed'][value]}'; expected one of {', '.join(meta['choices'])}", file, dotted)
            raise ScenarioError(f"expected one of {', '.join(meta['choices'])}; got '{value}'{_suggest(value, meta['choices'])}", file, dotted)
        if meta.get("path") and value:
            return _resolve_path(value, file, dotted)
        return value
    if meta.get("table"):  # a list of tables: the rows are checked by the code that reads them (validate_consistency)
        if not isinstance(value, list) or not all(isinstance(v, dict) for v in value):
            raise ScenarioError(f"expected a list of tables ([[{dotted}]]), got {value!r}", file, dotted)
        return [dict(v) for v in value]
    if isinstance(default, list):
        if not isinstance(value, list) or not value:
            raise ScenarioError(f"expected a non-empty list of numbers{unit}, got {value!r}", file, dotted)
        return [_check_number(v, meta, file, dotted, unit, as_int=False) for v in value]
    return _check_number(value, meta, file, dotted, unit, as_int=isinstance(default, int))


def _resolve_path(value: str, origin: str, dotted: str) -> str:
    """An existing file, relative to the scenario file ``origin`` (else the working directory)."""
    p = Path(value).expanduser()
    if not p.is_absolute():
        o = Path(origin)
        p = (o.parent if o.suffix.lower() == ".toml" else Path.cwd()) / p
    if not p.is_file():
        raise ScenarioError(f"expected an existing file, not found: {p}", origin, dotted)
    return str(p.resolve())


def _check_number(value: Any, meta: dict, file: str, dotted: str, unit: str, as_int: bool) -> float | int:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        kind = "an integer" if as_int else "a number"
        raise ScenarioError(f"expected {kind}{unit}, got {value!r}", file, dotted)
    if as_int and not isinstance(value, int):
        raise ScenarioError(f"expected an integer, got {value!r}", file, dotted)
    if math.isnan(value):
        raise ScenarioError("expected a number, got nan", file, dotted)
    low, high = meta["low"], meta["high"]
    if low is not None:
        ok = value >= low if meta["low_inclusive"] else value > low
        if not ok:
            rel = ">=" if meta["low_inclusive"] else ">"
            raise ScenarioError(f"expected a value {rel} {low:g}{unit}, got {value!r}", file, dotted)
    if high is not None and value > high:
        raise ScenarioError(f"expected a value <= {high:g}{unit}, got {value!r}", file, dotted)
    return int(value) if as_int else float(value)


def _read_toml(path: Path) -> dict:
    try:
        with open(path, "rb") as fh:
            return tomllib.load(fh)
    except FileNotFoundError:
        raise ScenarioError("scenario file not found", str(path)) from None
    except IsADirectoryError:
        raise ScenarioError("expected a TOML file, got a directory", str(path)) from None
    except tomllib.TOMLDecodeError as exc:
        raise ScenarioError(f"not valid TOML: {exc}", str(path)) from None


def load_scenario(path: str | Path, overrides: dict | None = None) -> Scenario:
    """Load, validate and resolve a scenario file.

    Parameters
    ----------
    path
        TOML file.
    overrides
        Optional nested dict ``{section: {key: value}}`` applied after the file (e.g. by sweeps).

    Returns
    -------
    Scenario
        The resolved scenario with the source of every value.

    Raises
    ------
    ScenarioError
        Unknown key or section, wrong type, or a value outside its physical range;
        the message names the file, the key and what was expected.
    """
    path = Path(path)
    data = _read_toml(path)
    base = data.get("base")
    bundled = bundled_scenario_path()
    if base is not None:
        if not isinstance(base, str):
            raise ScenarioError("expected the path of a base scenario file", str(path), "base")
        if _is_set_name(base) and base not in BUNDLED_SETS:
            raise ScenarioError(f"expected the path of a .toml scenario file or a bundled parameter set "
                                f"({', '.join(BUNDLED_SETS)}), got '{base}'{_suggest(base, BUNDLED_SETS)}", str(path), "base")
        base_path = bundled_scenario_path(base) if _is_set_name(base) else (path.parent / base).resolve()
        if base_path == path.resolve():
            raise ScenarioError("a scenario cannot be its own base", str(path), "base")
        scenario = load_scenario(base_path)
    elif path.resolve() != bundled.resolve():
        scenario = default_scenario()
    else:
        scenario = Scenario()
    scenario = apply_overrides(scenario, data, str(path))
    if overrides:
        scenario = apply_overrides(scenario, overrides, "override")
    return dataclasses.replace(scenario, file=str(path))


def scenario_from_toml_text(text: str, origin: str = "scenario text") -> Scenario:
    """A scenario from resolved TOML text (as stored in result files and sent to campaign workers)."""
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ScenarioError(f"not valid TOML: {exc}", origin) from None
    data.pop("base", None)
    return apply_overrides(Scenario(), data, origin)


def apply_overrides(scenario: Scenario, data: dict, origin: str) -> Scenario:
    """Return ``scenario`` with the values of a nested dict applied and validated.

    Parameters
    ----------
    scenario
        Starting point.
    data
        ``{"name": ..., section: {key: value}}`` as read from TOML.
    origin
        Recorded as the source of each value set here (file name).
    """
    sources = dict(scenario.sources)
    changes: dict[str, Any] = {}
    for key, value in data.items():
        if key in TOP_LEVEL_KEYS:
            if key != "base":
                if not isinstance(value, str):
                    raise ScenarioError("expected a text value", origin, key)
                changes[key] = value
            continue
        if key not in SECTIONS:
            raise ScenarioError(f"unknown section{_suggest(key, list(SECTIONS) + list(TOP_LEVEL_KEYS))}; "
                                f"expected one of {', '.join(SECTIONS)}", origin, key)
        if not isinstance(value, dict):
            raise ScenarioError("expected a table of parameters", origin, key)
        cls = SECTIONS[key]
        by_name = {f.name: f for f in dataclasses.fields(cls)}
        section_changes = {}
        for name, v in value.items():
            dotted = f"{key}.{name}"
            if name not in by_name:
                raise ScenarioError(f"unknown parameter{_suggest(name, by_name)}", origin, dotted)
            checked = _check_value(v, by_name[name], origin, dotted)
            if checked != getattr(getattr(scenario, key), name):
                sources[dotted] = f"set in {Path(origin).name}" if origin != "override" else "override"
            section_changes[name] = checked
        changes[key] = dataclasses.replace(getattr(scenario, key), **section_changes)
    scenario = dataclasses.replace(scenario, sources=sources, **changes)
    validate_consistency(scenario, origin)
    return scenario


def validate_consistency(scenario: Scenario, origin: str) -> None:
    """Checks that involve several parameters at once."""
    t, v, s = scenario.track, scenario.vehicle, scenario.study
    ratio = t.sleeper_spacing_m / t.element_length_m
    if abs(ratio - round(ratio)) > 1e-6:
        raise ScenarioError(f"expected the sleeper spacing ({t.sleeper_spacing_m} m) to be a whole multiple of the "
                            f"element length", origin, "track.element_length_m")
    if v.wheelbase_m >= v.bogie_spacing_m:
        raise ScenarioError("expected the bogie wheelbase to be shorter than the bogie spacing", origin, "vehicle.wheelbase_m")
    if abs(v.pinion_offset_x_m) >= v.wheelbase_m / 2:
        raise ScenarioError("expected the pinion to sit between the wheelsets of its bogie", origin, "vehicle.pinion_offset_x_m")
    if v.pinion_mount == "wheelset" and (v.pinion_wheelset - 1) // 2 != v.pinion_bogie - 1:
        raise ScenarioError(f"expected a wheelset of the pinion bogie {v.pinion_bogie} ({2 * v.pinion_bogie - 1} or "
                            f"{2 * v.pinion_bogie}), got {v.pinion_wheelset}", origin, "vehicle.pinion_wheelset")
    from rackfem.vehicle.topology import validate_topology

    validate_topology(scenario, origin)
    if s.band_high_hz <= s.band_low_hz:
        raise ScenarioError("expected band_high_hz > band_low_hz", origin, "study.band_high_hz")
    if s.band_high_hz > scenario.solver.sample_rate_hz / 2:
        raise ScenarioError("expected the analysis band to lie below the Nyquist frequency (sample_rate_hz / 2)", origin, "study.band_high_hz")
    vehicle_length = v.bogie_spacing_m + v.wheelbase_m
    if t.layout == "ring":  # a ring travels with the train: it must hold the train, any start position works
        from rackfem.track.window import check_ring_fits

        check_ring_fits(t, vehicle_length, origin)
    elif s.start_position_m + vehicle_length + 2.0 > t.length_m:
        raise ScenarioError(f"the car (wheelsets spanning {vehicle_length:.1f} m) does not fit on the "
                            f"{t.length_m} m track from start_position_m = {s.start_position_m} m", origin, "study.start_position_m")
    validate_inertias(scenario, origin)
    irr = scenario.irregularity
    if irr.wavelength_max_m <= irr.wavelength_min_m:
        raise ScenarioError("expected wavelength_max_m > wavelength_min_m", origin, "irregularity.wavelength_max_m")
    if irr.polygon_wheel and not (irr.polygon_order > 0 and irr.polygon_amplitude_m > 0):
        raise ScenarioError("a polygonal wheel needs polygon_order > 0 and polygon_amplitude_m > 0", origin, "irregularity.polygon_wheel")
    if irr.roughness_wavelength_min_m >= irr.wavelength_min_m:
        raise ScenarioError("expected roughness_wavelength_min_m < wavelength_min_m (roughness is the shorter band)", origin,
                            "irregularity.roughness_wavelength_min_m")
    for part in ("rail_roughness", "wheel_roughness"):
        if getattr(irr, part) == "file":
            from rackfem.excitation.roughness import read_roughness_csv  # a readable one-third-octave spectrum
            try:
                read_roughness_csv(getattr(irr, f"{part}_file"))
            except (ValueError, OSError) as exc:
                raise ScenarioError(f"expected a readable roughness spectrum file (wavelength_mm, level_dB): {exc}", origin,
                                    f"irregularity.{part}_file") from None
    c = scenario.contact
    if c.profile == "measured" and not c.wheel_profile_file:
        raise ScenarioError("contact.profile = 'measured' needs a wheel profile file", origin, "contact.wheel_profile_file")
    if c.profile != "conical" and not 0.5 * t.gauge_m < c.back_to_back_m < t.gauge_m - 0.04:
        raise ScenarioError(f"expected the back-to-back distance between half the gauge and the gauge minus two "
                            f"20 mm flanges ({t.gauge_m - 0.04:g} m), got {c.back_to_back_m:g} m", origin, "contact.back_to_back_m")
    s.check(origin, scenario.solver.sample_rate_hz)
    from rackfem.track.alignment import check_alignment

    check_alignment(scenario, origin)
    scenario.drive.check(scenario, origin)
    scenario.rack_entry.check(scenario, origin)


#: Principal inertias (x, y, z) of every rigid body, as vehicle parameter names; the pinion's
#: transverse value serves for x and z.
BODY_INERTIAS = {
    "car body": ("carbody_inertia_x_kg_m2", "carbody_inertia_y_kg_m2", "carbody_inertia_z_kg_m2"),
    "bogie frame": ("bogie_inertia_x_kg_m2", "bogie_inertia_y_kg_m2", "bogie_inertia_z_kg_m2"),
    "wheelset": ("wheelset_inertia_x_kg_m2", "wheelset_inertia_y_kg_m2", "wheelset_inertia_z_kg_m2"),
    "pinion": ("pinion_inertia_xz_kg_m2", "pinion_inertia_y_kg_m2", "pinion_inertia_xz_kg_m2"),
}


def validate_inertias(scenario: Scenario, origin: str) -> None:
    """Every body's principal inertias must be physically possible.

    For any mass distribution ``I_x + I_y >= I_z`` (and its permutations), since
    ``I_x + I_y - I_z = 2 * integral(z^2 dm) >= 0``. A rigid wheelset spins about y with its
    inertia diagonal in the body frame, so it must also be axisymmetric (``I_x = I_z``):
    otherwise its roll and yaw inertia alternate at twice the rotation frequency.

    Raises
    ------
    ScenarioError
        Naming the inertia that exceeds the sum of the other two, or the wheelset's yaw inertia.
    """
    v = scenario.vehicle
    for body, names in BODY_INERTIAS.items():
        values = [getattr(v, n) for n in names]
        for i in range(3):
            others = sum(values) - values[i]
            if values[i] > others * (1.0 + 1e-12):
                j, k = [names[m] for m in range(3) if m != i]
                raise ScenarioError(f"impossible {body} inertia: {values[i]:g} kg m^2 exceeds the sum of the other two "
                                    f"principal inertias ({j} + {k} = {others:g} kg m^2; triangle inequality)",
                                    origin, f"vehicle.{names[i]}")
    ix, iz = v.wheelset_inertia_x_kg_m2, v.wheelset_inertia_z_kg_m2
    if abs(ix - iz) > 1e-9 * max(ix, iz):
        raise ScenarioError(f"a wheelset is axisymmetric: expected wheelset_inertia_z_kg_m2 equal to wheelset_inertia_x_kg_m2 "
                            f"({ix:g} kg m^2), got {iz:g} kg m^2", origin, "vehicle.wheelset_inertia_z_kg_m2")




def _toml_value(value: Any) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, str):
        return '"' + value.replace("\\", "\\\\").replace('"', '\\"') + '"'
    if isinstance(value, list):
        return "[" + ", ".join(_toml_value(v) for v in value) + "]"
    if isinstance(value, dict):
        return "{" + ", ".join(f"{k} = {_toml_value(v)}" for k, v in value.items()) + "}"
    if isinstance(value, float):
        if math.isinf(value):
            return "inf" if value > 0 else "-inf"
        return repr(value)
    return str(value)


def scenario_to_toml(scenario: Scenario, with_sources: bool = True) -> str:
    """Serialise a resolved scenario as TOML (comments give unit and source)."""
    lines = [f"name = {_toml_value(scenario.name)}", f"description = {_toml_value(scenario.description)}", ""]
    current = None
    for section, key, value, unit, source in scenario.items():
        if section != current:
            if current is not None:
                lines.append("")
            lines.append(f"[{section}]")
            current = section
        line = f"{key} = {_toml_value(value)}"
        if with_sources:
            line = f"{line:<58s} # [{unit}] {source}"
        lines.append(line)
    return "\n".join(lines) + "\n"


def describe(scenario: Scenario) -> str:
    """A human-readable table of every resolved parameter with unit and source."""
    out = [f"scenario: {scenario.name}", f"file: {scenario.file or '(built-in)'}", ""]
    current = None
    for section, key, value, unit, source in scenario.items():
        if section != current:
            out.append(f"[{section}]")
            current = section
        val = f"{value:.6g}" if isinstance(value, float) else _toml_value(value)
        out.append(f"  {key:<44s} {val:>22s} {unit:<10s} {source}")
    return "\n".join(out)
