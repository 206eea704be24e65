"""The OTPA study: training and validation runs, OTPA, true path contributions, figures, summary.

Sources are the vertical accelerations of the four secondary-suspension seats on the bogies,
the target the car-body centre-of-mass vertical acceleration (paper Sec. 3.2).

The truth
---------
Beyond the paper, the simulation knows the force of every secondary suspension on the car
body. The car body is rigid and the secondary suspensions are the only vertical force paths
into it (a longitudinal traction rod adds no vertical force), so its vertical centre-of-mass
acceleration is exactly ``sum_i F_i,z / m_c`` (plus the constant gravity part, which the
spectra remove with the record mean). ``F_i,z / m_c`` *is* the true contribution of path i;
``true_sum_residual_db`` in the summary checks the sum against the recorded target.

The OTPA contribution of path i is ``X_i H_i``: the seat acceleration times the fitted
transmissibility. The two agree where the car body's own motion at a seat is small against the
bogie's motion (above the car-body modes); near the body modes (a few Hz) the force of each
suspension also carries the body's reaction to all the other paths, which OTPA distributes over
the paths in proportion to their sources. With the Ziyang secondary suspension this difference
of definitions is small: on an exactly solved rigid car body the two agree within about 2 points,
even with 96 % of the target energy in 3-20 Hz (``tests/campaigns/test_otpa_study.py``).

Shares
------
OTPA and truth are compared with one phase-aware share, :func:`rackfem.analysis.otpa.projection_shares`:
each path's segment spectrum projected on the target spectrum the paths make,
``100 * sum Re(C_i conj(T)) / sum |T|^2`` over the lines of the band and all segments
(docs/interface.md, ``## summary.json``). It is reported for the whole analysis band and for the
sub-bands :data:`SUB_BANDS_HZ` (each with its share of the target energy).
"""

from __future__ import annotations

import logging
import math
import time
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

from rackfem._io import atomic_write_json
from rackfem.campaigns.executor import RunSpec, run_campaign
from rackfem.errors import RackfemUserError
from rackfem.excitation.builder import run_seed
from rackfem.results.file import Result
from rackfem.scenario import Scenario, scenario_to_toml
from rackfem.scenario.parameters import SweepParameters

log = logging.getLogger(__name__)

SOURCES = [f"secondary_{i}_acc_z" for i in range(1, 5)]
TARGET = "carbody_acc_z"
FORCES = [f"secondary_{i}_force_z" for i in range(1, 5)]
#: Position of the secondary suspension of each path (docs/interface.md: signal numbering).
PATH_NAMES = ["pinion bogie, left", "other bogie, left", "pinion bogie, right", "other bogie, right"]
PATH_LABELS = [f"path {i} ({name})" for i, name in enumerate(PATH_NAMES, start=1)]
#: Sub-bands of the share report, Hz (the lowest starts at the analysis band if that is higher).
SUB_BANDS_HZ = ((1.0, 20.0), (20.0, 100.0), (100.0, 500.0))
#: Fewest half-overlapping segments a record must hold; shorter records coarsen the lines.
MIN_SEGMENTS = 4
#: The paper's numbers at its validation speeds (Secs. 4.1-4.3).
PAPER_NUMBERS = {
    20.0: {"pinion_acc_mean_m_per_s2": 34.93, "mesh_load_kn": 55.19, "path_shares_percent": [34.53, 17.45, 33.52, 15.5],
           "carbody_level_db": "below 130 dB re 1e-6 m/s^2 over 0-500 Hz"},
    30.0: {"pinion_acc_mean_m_per_s2": 41.97, "mesh_load_kn": 62.73, "path_shares_percent": [42.62, 9.37, 40.02, 7.63],
           "carbody_level_db": "143.5 dB re 1e-6 m/s^2 at its maximum"},
}
UNIT_HYPOTHESIS = ("hypothesis, not a fact: the paper's levels may be accelerations in mm/s^2 (the Abaqus mm-t-s unit "
                   "system) put into 20 lg(a / 1e-6 m/s^2), which adds exactly 60 dB; 130 dB re 1e-6 m/s^2 would be "
                   "3.2 m/s^2 RMS at the centre of mass of a rigid 32 t body, some 100 kN of secondary force at 200-360 Hz")


def _steady(result: Result, names) -> np.ndarray:
    """(n_samples, len(names)) of the signals ``names`` after the run-in (:meth:`Result.steady`)."""
    steady = result.steady()
    return np.column_stack([steady[n] for n in names])


def true_contributions(result: Result, carbody_mass_kg: float) -> np.ndarray:
    """(n_samples, 4) true path contributions F_i,z / m_c to the car-body vertical acceleration."""
    return _steady(result, FORCES) / carbody_mass_kg


@dataclass
class SpectralSettings:
    """Segmenting of the analysis: segment length, overlap, line spacing and band."""

    nperseg: int
    noverlap: int
    resolution_hz: float
    band_hz: tuple[float, float]
    notes: list[str] = field(default_factory=list)


def spectral_settings(scenario: Scenario, fs: float, shortest_record: int) -> SpectralSettings:
    """Segment length from ``study.frequency_resolution_hz``; coarser lines only for short records.

    A record must hold :data:`MIN_SEGMENTS` segments. If the shortest analysed record is too short
    for the requested lines (a shortened ``--duration``), the lines are coarsened to the finest that
    fits and the band start is raised to 3 lines; both are logged and noted in the summary.
    """
    st = scenario.study
    nperseg = int(round(fs / st.frequency_resolution_hz))
    notes = []
    need = lambda n: n + (MIN_SEGMENTS - 1) * (n - int(round(st.overlap * n)))  # noqa: E731
    if shortest_record < need(nperseg):
        fit = int(shortest_record / (1 + (MIN_SEGMENTS - 1) * (1 - st.overlap)))
        while fit > 16 and need(fit) > shortest_record:
            fit -= 1
        if fit < 16:
            raise RackfemUserError(f"the analysed records ({shortest_record} samples) are too short for OTPA: lengthen "
                                   f"study.duration_s (at least {need(nperseg) / fs:.2f} s for "
                                   f"{st.frequency_resolution_hz:g} Hz lines)")
        msg = (f"records of {shortest_record / fs:.2f} s hold fewer than {MIN_SEGMENTS} segments of {nperseg / fs:.2f} s: "
               f"lines coarsened from {st.frequency_resolution_hz:g} Hz to {fs / fit:.3g} Hz; lengthen study.duration_s "
               f"to at least {need(nperseg) / fs:.2f} s for the requested lines")
        log.warning(msg)
        notes.append(msg)
        nperseg = fit
    df = fs / nperseg
    lo = st.band_low_hz
    if lo < 3.0 * df * (1 - 1e-9):
        lo = 3.0 * df
        notes.append(f"analysis band starts at {lo:.3g} Hz (3 lines of {df:.3g} Hz)")
    return SpectralSettings(nperseg, int(round(st.overlap * nperseg)), df, (lo, st.band_high_hz), notes)


def _sub_bands(band: tuple[float, float]) -> list[tuple[str, tuple[float, float]]]:
    """The sub-bands inside ``band``; they tile it: each upper edge belongs to the next sub-band."""
    out = []
    for k, (lo, hi) in enumerate(SUB_BANDS_HZ):
        a, b = max(lo, band[0]), min(hi, band[1])
        if b > a:
            last = k == len(SUB_BANDS_HZ) - 1 or b >= band[1]
            out.append((f"{a:g}-{b:g}Hz", (a, b if last else float(np.nextafter(b, -np.inf)))))
    return out


def _shares_block(c_otpa: np.ndarray, c_true: np.ndarray, f: np.ndarray, band: tuple[float, float]) -> dict:
    from rackfem.analysis.otpa import projection_shares

    o = projection_shares(c_otpa, f, band)
    t = projection_shares(c_true, f, band)
    return {"otpa_path_shares_percent": [float(x) for x in np.ravel(o)],
            "true_path_shares_percent": [float(x) for x in np.ravel(t)],
            "max_abs_difference_points": float(np.max(np.abs(np.ravel(o) - np.ravel(t))))}


@dataclass
class ValidationAnalysis:
    """The OTPA and true spectra of one validation run (inputs of the figures)."""

    speed_kmh: float
    frequencies: np.ndarray
    simulated: np.ndarray
    synthesized: np.ndarray
    otpa_contribution_rms: np.ndarray
    true_contribution_rms: np.ndarray
    otpa_shares: np.ndarray
    true_shares: np.ndarray
    sub_band_shares: dict


def _validation_block(r: Result, model, fs: float, sp: SpectralSettings, scenario: Scenario,
                      truncation: str) -> tuple[dict, ValidationAnalysis]:
    """Synthesis, shares and levels of one validation run against its truth: its block of
    ``summary["validation"]`` and its :class:`ValidationAnalysis` for the figures."""
    from rackfem.analysis import levels
    from rackfem.analysis.otpa import band_energy_fraction, segment_spectra

    st = scenario.study
    f = model.frequencies
    band = sp.band_hz
    m_c = scenario.vehicle.carbody_mass_kg
    lines = np.rint(f / sp.resolution_hz).astype(int)
    v = float(r.attrs["speed_kmh"])
    x = _steady(r, SOURCES)
    y = _steady(r, [TARGET])
    syn = model.synthesize(x, y)
    c_otpa = syn.segment_contributions[..., 0]
    _, zt = segment_spectra(true_contributions(r, m_c), fs, sp.nperseg, sp.noverlap, st.window)
    c_true = zt[lines]
    _, zy = segment_spectra(y, fs, sp.nperseg, sp.noverlap, st.window)
    whole = _shares_block(c_otpa, c_true, f, band)
    # the rigid-body identity: the true contributions add up to the recorded target
    sum_res = np.abs(c_true.sum(axis=2) - zy[lines][..., 0]) ** 2
    sum_res_db = 10 * np.log10(sum_res.sum() / (np.abs(zy[lines]) ** 2).sum())
    subs = {}
    for name, sb in _sub_bands(band):
        block = _shares_block(c_otpa, c_true, f, sb)
        block["band_hz"] = [float(sb[0]), float(np.round(sb[1], 9))]
        block["target_energy_fraction"] = band_energy_fraction(c_true, f, sb, band)
        subs[name] = block
    err = syn.band_level_error_db[:, 0]
    bands = syn.band_levels_hz
    in_band = (bands >= 20.0) & (bands <= band[1])
    sim_level = syn.simulated_level_db()[:, 0]
    peaks = sorted(_peak_frequencies(f, sim_level, 3))
    energy = syn.path_shares(band_hz=band, method="energy")[:, 0]
    block = {
        "speed_kmh": v,
        "mesh_frequency_hz": v / 3.6 / scenario.rack.pitch_m,
        "otpa_path_shares_percent": whole["otpa_path_shares_percent"],
        "true_path_shares_percent": whole["true_path_shares_percent"],
        "max_abs_share_difference_points": whole["max_abs_difference_points"],
        "sub_bands": subs,
        "otpa_path_energy_shares_percent": [float(e) for e in energy],
        "truncation": truncation,
        "true_sum_residual_db": float(sum_res_db),
        "overall_level_simulated_db": float(levels.overall_level(f, syn.simulated[:, 0], kind="rms")),
        "overall_level_synthesized_db": float(levels.overall_level(f, np.abs(syn.target[:, 0]), kind="rms")),
        "overall_level_error_db": float(syn.overall_level_error_db[0]),
        "max_line_level_simulated_db": float(np.max(sim_level)),
        "third_octave_band_error_db_max_abs_20_500hz": float(np.nanmax(np.abs(err[in_band]))) if in_band.any() else None,
        "third_octave_bands_hz": [float(b) for b in bands[in_band]],
        "third_octave_band_error_db": [float(e) for e in err[in_band]],
        "target_peak_frequencies_hz": peaks,
    }
    detail = ValidationAnalysis(
        speed_kmh=v, frequencies=f, simulated=syn.simulated[:, 0], synthesized=np.abs(syn.target[:, 0]),
        otpa_contribution_rms=syn.contribution_rms[:, :, 0], true_contribution_rms=np.sqrt(np.mean(np.abs(c_true) ** 2, axis=1)),
        otpa_shares=np.array(whole["otpa_path_shares_percent"]), true_shares=np.array(whole["true_path_shares_percent"]),
        sub_band_shares=subs)
    return block, detail


def analyse_otpa(train: list[Result], validate: list[Result], scenario: Scenario) -> tuple[dict, list[ValidationAnalysis]]:
    """OTPA on the training runs, synthesis and shares of every validation run, against the truth.

    Needs only the signals ``secondary_i_acc_z``, ``secondary_i_force_z`` and ``carbody_acc_z``.

    Returns
    -------
    summary : dict
        The analysis part of summary.json (see docs/interface.md, ``## summary.json``).
    details : list of ValidationAnalysis
        One per validation run, for the figures.
    """
    from rackfem.analysis.otpa import fit_otpa, parse_truncation_text
    from rackfem.analysis.otpa_cv import cross_validate_truncation

    st = scenario.study
    if not train or not validate:
        raise RackfemUserError("an OTPA study needs at least one training and one validation run")
    fs = train[0].sample_rate_hz
    lengths = [len(r.steady().time) for r in train + validate]
    sp = spectral_settings(scenario, fs, min(lengths))
    band = sp.band_hz
    xs = [_steady(r, SOURCES) for r in train]
    ys = [_steady(r, [TARGET]) for r in train]
    kw = dict(nperseg=sp.nperseg, noverlap=sp.noverlap, window=st.window, band_hz=band)
    cv = None
    if st.truncation == "cv":
        if len(train) < 2:
            raise RackfemUserError("study.truncation = 'cv' needs at least two training speeds; set a rule such as 'none'")
        cv = cross_validate_truncation(xs, ys, fs, [parse_truncation_text(t) for t in st.truncation_rules()], **kw)
        truncation = cv.chosen
    else:
        truncation = parse_truncation_text(st.truncation)
    model = fit_otpa(xs, ys, fs, truncation=truncation, **kw)
    summary = {
        "frequency_resolution_hz": float(sp.resolution_hz),
        "frequency_resolution_requested_hz": float(st.frequency_resolution_hz),
        "record_length_s": float(min(lengths) / fs),
        "segment_length_s": float(sp.nperseg / fs),
        "segments_per_record": [int(1 + (n - sp.nperseg) // (sp.nperseg - sp.noverlap)) for n in lengths],
        "analysis_band_hz": [float(band[0]), float(band[1])],
        "share_definition": "projection: 100 * sum over lines and segments of Re(C_i conj(T)) / sum |T|^2, T = sum_j C_j "
                            "(docs/interface.md, summary.json)",
        "sub_bands_hz": {name: [float(a), float(np.round(b, 9))] for name, (a, b) in _sub_bands(band)},
        "sub_band_edges": "a line at an inner edge (20, 100 Hz) belongs to the higher sub-band",
        "truncation": {"rule": str(truncation), "setting": st.truncation,
                       "cross_validation": cv.as_dict() if cv is not None else None},
        "training_speeds_kmh": [float(r.attrs["speed_kmh"]) for r in train],
        "kept_rank": {"min": int(model.kept_rank.min()), "median": float(np.median(model.kept_rank)),
                      "max": int(model.kept_rank.max())},
        "condition_number_median": float(np.median(model.condition_number)),
        "notes": list(sp.notes),
        "validation": {},
    }
    details = []
    for r in validate:
        block, detail = _validation_block(r, model, fs, sp, scenario, str(truncation))
        summary["validation"][f"{detail.speed_kmh:g}kmh"] = block
        details.append(detail)
    return summary, details


def run_diagnostics(result: Result, scenario: Scenario) -> dict:
    """Contact loss, mean mesh force against the static balance, pinion acceleration of one run.

    * wheel-rail contact loss: share of the analysed samples in which any ``wheel_k_normal_force <= 0``;
    * pinion-rack contact loss: share of samples with ``pinion_mesh_force <= 0`` or, where the
      ``pinion_mesh_state`` signal is recorded, the driving flank out of contact (state 0: separated,
      -1: back flank only);
    * static balance of the mesh force: ``(M g sin(theta) + R(v)) / cos(alpha)`` with M the car's total
      mass, theta the gradient, R the running resistance at the run's speed and alpha the pressure angle
      (the mesh force signal is the normal tooth force).
    """
    from rackfem.gear.mesh_force import BACK_FLANK, SEPARATED
    from rackfem.vehicle.builder import GRAVITY_M_PER_S2

    out: dict = {}
    steady = result.steady()
    sig = steady.signals
    wheels = [f"wheel_{k}_normal_force" for k in range(1, 9) if f"wheel_{k}_normal_force" in sig]
    if wheels:
        lost = np.column_stack([sig[w] <= 0.0 for w in wheels])
        out["wheel_rail_contact_loss_share"] = float(np.mean(lost.any(axis=1)))
        out["wheel_rail_contact_loss_share_worst_wheel"] = float(lost.mean(axis=0).max())
    if "pinion_mesh_force" in sig:
        mesh = sig["pinion_mesh_force"]
        lost = mesh <= 0.0
        if "pinion_mesh_state" in sig:
            state = np.rint(sig["pinion_mesh_state"])
            lost |= (state == SEPARATED) | (state == BACK_FLANK)
            out["pinion_back_flank_share"] = float(np.mean(state == BACK_FLANK))
        out["pinion_rack_contact_loss_share"] = float(np.mean(lost))
        v = scenario.vehicle
        speed = float(result.attrs.get("speed_kmh", 0.0)) / 3.6
        mass_t = v.total_mass_kg / 1000.0
        resistance = mass_t * (v.resistance_a_n_per_t + v.resistance_b_n_s_per_m_t * speed) + v.resistance_c_n_s2_per_m2 * speed**2
        alpha = math.radians(scenario.rack.pressure_angle_deg)
        balance = (v.total_mass_kg * GRAVITY_M_PER_S2 * math.sin(scenario.track.gradient_rad) + resistance) / math.cos(alpha)
        out["mean_mesh_force_n"] = float(mesh.mean())
        out["static_balance_mesh_force_n"] = float(balance)
        out["mean_mesh_force_vs_balance_percent"] = float(100.0 * (mesh.mean() / balance - 1.0))
        out["mesh_force_rms_fluctuation_n"] = float(mesh.std())
    if "pinion_acc_x" in sig and "pinion_acc_z" in sig:
        mag = np.hypot(sig["pinion_acc_x"], sig["pinion_acc_z"])
        out["pinion_acc_mean_magnitude_m_per_s2"] = float(mag.mean())
        out["pinion_acc_rms_m_per_s2"] = float(np.sqrt(np.mean(mag**2)))
    out["run_in_s"] = result.run_in_s
    out["record_length_s"] = float(len(steady.time) / result.sample_rate_hz)
    out["record_quarters"] = q = _quarters(steady)
    if "mean_mesh_force_n" in q and "static_balance_mesh_force_n" in out:
        dev = [100.0 * (m / out["static_balance_mesh_force_n"] - 1.0) for m in q["mean_mesh_force_n"]]
        q["mean_mesh_force_vs_balance_percent"] = dev
        if max(abs(d) for d in dev) > 20.0:
            log.warning("%g km/h: the mean mesh force of a quarter of the record is %+.0f %% off the static balance "
                        "(%.1f kN): the rack carries more than the train's weight component there",
                        float(result.attrs.get("speed_kmh", float("nan"))), max(dev, key=abs),
                        out["static_balance_mesh_force_n"] / 1e3)
    seed = result.attrs.get("seed")
    if seed is None and "scenario_toml" in result.attrs:
        try:
            from rackfem.scenario import scenario_from_toml_text

            seed = scenario_from_toml_text(result.attrs["scenario_toml"]).irregularity.seed
        except Exception:  # noqa: BLE001 - an unreadable stored scenario only loses the seed report
            seed = None
    out["seed"] = None if seed is None else int(seed)
    if "wall_time_s" in result.attrs:
        out["run_wall_time_s"] = float(result.attrs["wall_time_s"])
    return out


def _quarters(steady: Result) -> dict:
    """Statistics of each quarter of the analysed record (``steady``, :meth:`Result.steady`): has the start transient decayed?

    A stationary record has about the same values in every quarter; a start transient that
    outlives the run-in shows as a first quarter unlike the others (logged as a warning).
    """
    sig = steady.signals
    idx = np.array_split(np.arange(len(steady.time)), 4)
    out: dict = {}
    if TARGET in sig:
        out["carbody_acc_z_rms_m_per_s2"] = [float(np.std(sig[TARGET][i])) for i in idx]
    if "pinion_mesh_force" in sig:
        out["mean_mesh_force_n"] = [float(np.mean(sig["pinion_mesh_force"][i])) for i in idx]
    wheels = [f"wheel_{k}_normal_force" for k in range(1, 9) if f"wheel_{k}_normal_force" in sig]
    if wheels:
        out["wheel_rail_contact_loss_share"] = [float(np.mean(np.column_stack([sig[w][i] <= 0.0 for w in wheels]).any(axis=1)))
                                                for i in idx]
    rms = out.get("carbody_acc_z_rms_m_per_s2")
    if rms and min(rms[1:]) > 0:
        out["first_to_last_quarters_rms_ratio"] = float(rms[0] / np.mean(rms[1:]))
        if out["first_to_last_quarters_rms_ratio"] > 2.0:
            log.warning("%g km/h: the car-body acceleration RMS of the first quarter of the record is %.1f times that of the "
                        "others: the start transient outlives the run-in (solver.run_in_s)",
                        float(steady.attrs.get("speed_kmh", float("nan"))), out["first_to_last_quarters_rms_ratio"])
    return out


def paper_comparison(summary: dict) -> dict:
    """Our numbers beside the paper's at its validation speeds (20 and 30 km/h)."""
    out = {"unit_hypothesis": UNIT_HYPOTHESIS, "speeds": {}}
    for tag, v in summary["validation"].items():
        paper = PAPER_NUMBERS.get(float(v["speed_kmh"]))
        if paper is None:
            continue
        d = v.get("run", {})
        mesh = d.get("mean_mesh_force_n")
        out["speeds"][tag] = {
            "pinion_acc_mean_m_per_s2": {"paper": paper["pinion_acc_mean_m_per_s2"], "ours": d.get("pinion_acc_mean_magnitude_m_per_s2")},
            "mesh_load_kn": {"paper": paper["mesh_load_kn"], "ours_mean": None if mesh is None else mesh / 1e3,
                             "static_balance": None if "static_balance_mesh_force_n" not in d else d["static_balance_mesh_force_n"] / 1e3},
            "carbody_level_db_re_1e-6_m_per_s2": {
                "paper": paper["carbody_level_db"], "ours_overall": v["overall_level_simulated_db"],
                "ours_max_line": v["max_line_level_simulated_db"], "ours_line_spacing_hz": summary["frequency_resolution_hz"],
                "ours_overall_plus_60db_if_the_hypothesis_holds": v["overall_level_simulated_db"] + 60.0},
            "path_shares_percent": {"paper": paper["path_shares_percent"], "ours_otpa": v["otpa_path_shares_percent"],
                                    "ours_true": v["true_path_shares_percent"]},
        }
    return out


_COMFORT_SIGNALS = (["carbody_acc_x", "carbody_acc_y", "carbody_acc_z", "train_speed"]
                    + [f"wheel_{k}_{q}_force" for k in range(1, 9) for q in ("normal", "lateral")])


def analyse(train: list[Result], validate: list[Result], scenario: Scenario, out_dir: Path) -> dict:
    """Fit OTPA on the training runs, synthesize each validation run, write figures, return the summary."""
    from rackfem.figures import otpa as figures_otpa

    out_dir = Path(out_dir)
    summary, details = analyse_otpa(train, validate, scenario)
    band = tuple(summary["analysis_band_hz"])
    df = summary["frequency_resolution_hz"]
    for r, d in zip(validate, details):
        tag = f"{d.speed_kmh:g}kmh"
        block = summary["validation"][tag]
        block["run"] = run_diagnostics(r, scenario)
        figures_otpa.plot_target_comparison(d.frequencies, d.simulated, d.synthesized, out_dir / f"fig10_target_{tag}.png",
                                            band_hz=band, line_spacing_hz=df,
                                            title=f"Car-body vertical acceleration at the centre of mass, {d.speed_kmh:g} km/h")
        figures_otpa.plot_contribution_spectra(d.frequencies, d.otpa_contribution_rms, out_dir / f"fig11_contributions_{tag}.png",
                                               band_hz=band, path_labels=PATH_LABELS, true_contributions=d.true_contribution_rms,
                                               line_spacing_hz=df, title=f"Path contributions to the car-body acceleration, {d.speed_kmh:g} km/h")
        figures_otpa.plot_share_comparison(d.otpa_shares, d.true_shares, out_dir / f"fig12_path_shares_{tag}.png",
                                           path_labels=PATH_NAMES, sub_bands=d.sub_band_shares,
                                           title=f"Path shares of the car-body vertical acceleration, {d.speed_kmh:g} km/h "
                                                 f"({band[0]:g}-{band[1]:g} Hz, truncation {block['truncation']})")
        # comfort and pinion figures need the vehicle signals of a simulated run
        if all(n in r.signals for n in _COMFORT_SIGNALS):
            block["comfort"] = _comfort(r, scenario, out_dir / f"comfort_{tag}.png")
        if all(n in r.signals for n in ("pinion_mesh_force", "pinion_acc_x", "pinion_acc_z")):
            _plot_pinion(r, out_dir / f"fig16_17_pinion_{tag}.png", d.speed_kmh)
        safety = _rack_safety(r, scenario)
        if safety is not None:
            block["rack_safety"] = safety
    summary["training_runs"] = {f"{float(r.attrs['speed_kmh']):g}kmh": run_diagnostics(r, scenario) for r in train}
    summary["paper_comparison"] = paper_comparison(summary)
    return json_ready(summary)


def json_ready(obj):
    """``obj`` with every non-finite float (NaN, inf) replaced by ``None`` (strict JSON)."""
    if isinstance(obj, dict):
        return {k: json_ready(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [json_ready(v) for v in obj]
    if isinstance(obj, (float, np.floating)):
        return float(obj) if math.isfinite(obj) else None
    if isinstance(obj, np.integer):
        return int(obj)
    return obj


def _comfort(r: Result, scenario: Scenario, png: Path) -> dict:
    """ISO 2631-1, Sperling, EN 12299 style, Y/Q, dQ/Q and one-third-octave levels of one run, plus a PNG."""
    from rackfem.analysis.comfort import comfort_summary, plot_comfort

    s = r.steady()
    wheels = range(1, 9)
    signals = {
        "acc_x_m_s2": s["carbody_acc_x"], "acc_y_m_s2": s["carbody_acc_y"], "acc_z_m_s2": s["carbody_acc_z"],
        "wheel_lateral_force_n": np.column_stack([s[f"wheel_{k}_lateral_force"] for k in wheels]),
        "wheel_vertical_force_n": np.column_stack([s[f"wheel_{k}_normal_force"] for k in wheels]),
        "speed_m_s": float(np.mean(s["train_speed"])),
        "static_wheel_load_n": np.array([np.mean(s[f"wheel_{k}_normal_force"]) for k in wheels]),
    }
    out = comfort_summary(signals, r.sample_rate_hz)
    plot_comfort(signals, r.sample_rate_hz, png, title=f"{r.attrs['speed_kmh']:g} km/h")
    return out


def _rack_safety(r: Result, scenario: Scenario) -> dict | None:
    """The rack safety indices of a run (docs/interface.md, ``rack_safety``): those stored with the run
    (attribute ``rack_safety_json``), else computed from its signals; None for a record without the
    mesh and wheel forces (synthetic records)."""
    import json

    if "rack_safety_json" in r.attrs:
        return json.loads(str(r.attrs["rack_safety_json"]))
    if "pinion_mesh_force" not in r.signals or "wheel_1_normal_force" not in r.signals:
        return None
    from rackfem.simulation.run import rack_safety_json

    return json.loads(rack_safety_json(r, scenario))


def _peak_frequencies(f: np.ndarray, level_db: np.ndarray, n: int) -> list[float]:
    from scipy.signal import find_peaks

    idx, props = find_peaks(level_db, prominence=3.0)
    order = np.argsort(level_db[idx])[::-1][:n]
    return [float(f[i]) for i in idx[order]]


def _figure(figsize):
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=figsize, layout="constrained")
    FigureCanvasAgg(fig)
    return fig


def _plot_pinion(r: Result, path: Path, speed: float) -> None:
    r = r.steady()
    t = r.time
    win = t >= t[-1] - 0.2  # the end of the record: furthest from the start transient
    fig = _figure((9, 5))
    ax1, ax2 = fig.subplots(2, 1, sharex=True)
    ax1.plot(t[win], r["pinion_mesh_force"][win] / 1e3, lw=0.8)
    ax1.set_ylabel("pinion-rack contact load [kN]")
    ax1.set_title(f"Pinion mesh force and pinion acceleration, {speed:g} km/h, last 0.2 s of the record (cf. paper Figs. 16, 17)",
                  fontsize=10)
    ax2.plot(t[win], r["pinion_acc_x"][win], lw=0.8, label="x (along track)")
    ax2.plot(t[win], r["pinion_acc_z"][win], lw=0.8, label="z (normal)")
    ax2.set_ylabel("pinion acceleration [m/s$^2$]")
    ax2.set_xlabel("time [s]")
    ax2.legend()
    for ax in (ax1, ax2):
        ax.grid(alpha=0.3)
    fig.savefig(path, dpi=120)


def chatter_block(outcomes, results: list[Result]) -> dict:
    """The ``numerical_chatter`` block of summary.json: how many runs the check passed, and each flagged run
    (speed, role, signal and time of the first window above the limit, the largest ratio); a flagged run
    is logged as a warning (docs/model.md, "Numerical chatter check")."""
    from rackfem.simulation.stability import CHATTER_THRESHOLD, chatter_summary, result_chatter

    flagged, passed, unchecked = [], 0, 0
    for o, r in zip(outcomes, results):
        check = result_chatter(r.attrs)
        if check is None or not check.get("available", False):
            unchecked += 1
        elif check["passed"]:
            passed += 1
        else:
            flagged.append({"speed_kmh": o.spec.speed_kmh, "role": o.spec.label, "file": o.path.name,
                            "first_signal": check["first_signal"], "first_time_s": check["first_time_s"],
                            "max_ratio": check["max_ratio"], "threshold": check["threshold"]})
            log.warning("%s run at %g km/h: %s", o.spec.label, o.spec.speed_kmh, chatter_summary(check))
    return {"threshold": CHATTER_THRESHOLD, "passed_runs": passed, "unchecked_runs": unchecked, "flagged_runs": flagged}


def run_study(scenario: Scenario, out_dir: str | Path, workers: int | None = None, scheduler: str | None = None,
              duration_s: float | None = None, progress: bool = True) -> dict:
    """Run all training and validation speeds, then OTPA; write ``summary.json`` and figures.

    Each run gets its own excitation seed, :func:`run_seed` of ``study.seed``, its role and its
    speed, set as ``irregularity.seed`` of the run's scenario (so it is in the result file's
    scenario text and in the run's content hash).

    Returns
    -------
    dict
        The summary (also written to ``out_dir/summary.json``).
    """
    from rackfem.scenario import apply_overrides

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    st = scenario.study
    duration = st.duration_s if duration_s is None else duration_s
    # the [sweep] section does not change a study run: keep it out of the run keys so editing it reuses the runs
    base = replace(scenario, sweep=SweepParameters())
    t0 = time.perf_counter()
    speeds = [("train", v) for v in st.training_speeds_kmh] + [("validate", v) for v in st.validation_speeds_kmh]
    seeds = [run_seed(st.seed, label, v / 3.6) for label, v in speeds]
    specs = [RunSpec(scenario_to_toml(apply_overrides(base, {"irregularity": {"seed": seed}}, "study"), with_sources=False),
                     v, duration, label) for (label, v), seed in zip(speeds, seeds)]
    outcomes = run_campaign(specs, out / "runs", workers=workers, scheduler=scheduler, progress=progress)
    t_runs = time.perf_counter() - t0
    failed = [o for o in outcomes if o.status == "failed"]
    if failed:
        lines = "; ".join(f"{o.spec.speed_kmh:g} km/h: {o.error}" for o in failed)
        raise RackfemUserError(f"{len(failed)} run(s) failed ({lines}); their errors are in {out / 'runs'}") \
            if all("ScenarioError" in o.error or "RackfemUserError" in o.error for o in failed) else \
            RuntimeError(f"{len(failed)} run(s) failed: {lines}")
    results = [Result.load(o.path) for o in outcomes]
    train = [r for (label, _), r in zip(speeds, results) if label == "train"]
    validate = [r for (label, _), r in zip(speeds, results) if label == "validate"]
    summary = {"scenario": scenario.name, "study_seed": st.seed,
               "runs": [{"speed_kmh": o.spec.speed_kmh, "role": o.spec.label, "file": o.path.name, "status": o.status,
                         "seed": seed, "run_wall_time_s": float(r.attrs["wall_time_s"]) if "wall_time_s" in r.attrs else None,
                         "numerical_chatter_passed": (None if "numerical_chatter_passed" not in r.attrs
                                                      else bool(r.attrs["numerical_chatter_passed"]))}
                        for o, seed, r in zip(outcomes, seeds, results)],
               "operating_conditions": "each run has its own speed and its own excitation seed (irregularity.seed = "
                                       "run_seed(study.seed, role, speed)); nothing else varies"}
    summary["numerical_chatter"] = chatter_block(outcomes, results)
    t1 = time.perf_counter()
    summary.update(analyse(train, validate, scenario, out))
    reused = sum(o.status == "cached" for o in outcomes)
    summary["wall_time"] = {
        "campaign_s": time.perf_counter() - t0,
        "campaign_runs_s": t_runs,
        "analysis_s": time.perf_counter() - t1,
        "runs_simulated_now": len(outcomes) - reused,
        "runs_reused": reused,
        "runs_own_wall_time_total_s": float(sum(r.attrs.get("wall_time_s", 0.0) for r in results)),
        "note": "campaign_s is this invocation (reused runs cost nothing); run_wall_time_s of each run is its own "
                "simulation time when it was computed",
    }
    summary = json_ready(summary)
    atomic_write_json(out / "summary.json", summary)
    return summary


def study_variants(scenario: Scenario) -> list[tuple[str, Scenario]]:
    """The OTPA studies a scenario's ``[sweep]`` declares: one per combination of its non-speed axes.

    The speed axis of the sweep does not apply here (a study has its own training and validation
    speeds). Without swept gradient, car-body mass or mesh level, this is the scenario itself.

    Returns
    -------
    list of (label, scenario)
        ``label`` names the combination, e.g. ``"gradient_permille=60"``; ``""`` for the scenario itself.
    """
    import itertools

    from rackfem.scenario import apply_overrides
    from rackfem.campaigns.sweep import SWEEP_TARGETS

    sw = scenario.sweep
    axes = {name: sw.axis(name) for name in SWEEP_TARGETS if sw.axis(name)}
    if not axes:
        return [("", scenario)]
    out = []
    for combo in itertools.product(*axes.values()):
        nested: dict[str, dict] = {}
        for name, value in zip(axes, combo):
            section, key = SWEEP_TARGETS[name]
            nested.setdefault(section, {})[key] = value
        label = "_".join(f"{name}={value:g}" if isinstance(value, float) else f"{name}={value}" for name, value in zip(axes, combo))
        out.append((label, apply_overrides(scenario, nested, "sweep")))
    return out
