"""Typed parameter model of a rackfem scenario.

Every parameter is a dataclass field whose name carries its unit and whose metadata holds the
unit, the source of the default value (paper table or documented assumption) and the physical
range it must lie in. The defaults are the Ziyang rack test line of the reference paper
(Machines 13(6):482, 2025) with the assumptions of ``docs/paper.md``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, fields
from typing import Any

from rackfem.contact import creep as creep_laws
from rackfem.errors import ScenarioError

PAPER = "paper"
ERRATA = "docs/paper.md"


def param(
    default: Any,
    unit: str,
    source: str,
    *,
    low: float | None = None,
    high: float | None = None,
    low_inclusive: bool = False,
    choices: tuple[str, ...] | None = None,
    doc: str = "",
    path: bool = False,
    table: bool = False,
    renamed: dict[str, str] | None = None,
) -> Any:
    """Declare a scenario parameter.

    Parameters
    ----------
    default
        Default value (the Ziyang test line).
    unit
        Physical unit, ``"-"`` for dimensionless, ``""`` for text.
    source
        Where the default comes from (paper table, errata assumption, rationale).
    low, high
        Physical range; ``low`` is exclusive unless ``low_inclusive``; ``high`` is inclusive.
    choices
        Allowed values of a text parameter.
    doc
        One-line description.
    path
        A file path (text): a relative path is taken relative to the scenario file that sets
        it, stored absolute, and must exist.
    table
        A list of tables (TOML ``[[section.key]]``), possibly empty; its rows are validated by
        the code that reads them (called from ``validate_consistency``).
    renamed
        Former values of a text parameter -> their current names (refused, naming the new one).
    """
    meta = {
        "unit": unit,
        "source": source,
        "low": low,
        "high": high,
        "low_inclusive": low_inclusive,
        "choices": choices,
        "doc": doc,
        "path": path,
        "table": table,
        "renamed": renamed or {},
    }
    if isinstance(default, list):  # a list of tables is left out of the hash (frozen parameter sets are cache keys)
        return field(default_factory=lambda d=tuple(default): list(d), metadata=meta, hash=False if table else None)
    return field(default=default, metadata=meta)


POS = {"low": 0.0}
MESH_LEVELS = ("coarse", "medium", "fine", "xfine")
NONNEG = {"low": 0.0, "low_inclusive": True}


@dataclass(frozen=True)
class TrackParameters:
    """Ballasted track with two running rails and a Strub rack bar (paper Table 5)."""

    length_m: float = param(45.0, "m", "rackfem default: a 45 m ring holds the 16.4 m wheelset span with 14.3 m on each side; against a "
                            "150 m open track its wheel-rail, mesh and car-body signals differ by at most 0.7 % RMS (the mesh force) "
                            "and 0.14 dB in every one-third-octave band 1-500 Hz at 30 km/h (tests/track/test_window.py); a 30 m ring "
                            "(6.8 m on each side) gave 2 % and 3.9 dB; an open track must also hold the run",
                            low=5.0, high=2000.0)
    layout: str = param("ring", "", "rackfem: 'ring' (default) closes the track into a periodic ring of length_m that travels with "
                        "the train (each wheel and the pinion act at x mod length_m, excitations keep the travelled distance), so a run "
                        "may be of any length at constant cost; 'open' is a finite track with free ends that the run must not leave",
                        choices=("ring", "open"), doc="track layout: periodic moving ring or finite open track")
    gradient_permille: float = param(120.0, "permille", "paper Sec. 2.1.1: Ziyang test line 120 per mille", low=-480.0, low_inclusive=True, high=480.0,
                                     doc="track gradient in the direction of travel (+x): > 0 uphill, < 0 downhill (gravity drives "
                                         "the train, the pinion holds and brakes it); the paper cites rack lines up to 480 per mille")
    gauge_m: float = param(1.0, "m", ERRATA + ": metre gauge (Dujiangyan-Siguniangshan stock)", low=0.5, high=2.0)
    sleeper_spacing_m: float = param(0.6, "m", ERRATA + ": typical 0.6 m", low=0.2, high=1.5)
    element_length_m: float = param(0.3, "m", "docs/performance.md: 0.3 m Hermite elements measured fast and accurate to 2 kHz", low=0.01, high=1.5)
    beam_theory: str = param("euler_bernoulli", "", "rackfem default: Euler-Bernoulli rails and rack (the paper's model); "
                             "timoshenko: shear deformation and rotary inertia (interdependent interpolation element, "
                             "Friedman & Kosmatka 1993), which lowers the rail pinned-pinned frequency by about 21 %; "
                             "its shear strain is constant per element, so the pinned-pinned frequency converges as "
                             "L_e^2 (+3.5 % at 0.3 m, +0.9 % at 0.15 m): use element_length_m <= 0.15 m with it",
                             choices=("euler_bernoulli", "timoshenko"),
                             doc="bending theory of the rail and rack beam elements")
    rail_young_modulus_pa: float = param(2.06e11, "Pa", "steel", **POS)
    rail_density_kg_per_m3: float = param(7850.0, "kg/m^3", "steel", **POS)
    rail_area_m2: float = param(6.58e-3, "m^2", ERRATA + ": CHN50-like rail A = 65.8 cm^2", **POS)
    rail_inertia_vertical_m4: float = param(2.037e-5, "m^4", ERRATA + ": CHN50-like rail Iy = 2037 cm^4", **POS)
    rail_inertia_lateral_m4: float = param(3.77e-6, "m^4", "CHN50 rail Iz = 377 cm^4 (standard section table)", **POS)
    rail_poisson_ratio: float = param(0.3, "-", "steel; shear modulus G = E / (2 (1 + nu)) = 79.2 GPa (used with beam_theory = timoshenko)",
                                      low=0.0, high=0.499)
    rail_shear_coefficient_vertical: float = param(0.4, "-", "assumption: Timoshenko shear coefficient of a flat-bottom rail for vertical "
                                                   "bending (web shear): 0.4, the value commonly used for UIC60 in rail-vibration models (e.g. Thompson, "
                                                   "Railway Noise and Vibration, 2009; not checked against the printed table here); Grassie et al. "
                                                   "1982 used 0.34; used with beam_theory = timoshenko",
                                                   low=0.0, high=1.0)
    rail_shear_coefficient_lateral: float = param(0.5, "-", "assumption: Timoshenko shear coefficient of a flat-bottom rail for lateral "
                                                  "bending (head and foot flanges carry the shear): 0.5, the value commonly used for UIC60 (e.g. Thompson 2009; "
                                                  "not checked against the printed table here); used with beam_theory = timoshenko", low=0.0, high=1.0)
    rack_young_modulus_pa: float = param(2.06e11, "Pa", "steel", **POS)
    rack_mass_per_length_kg_per_m: float = param(35.0, "kg/m", ERRATA + ": Strub rack bar about 35 kg/m", **POS)
    rack_inertia_vertical_m4: float = param(8.0e-6, "m^4", "assumption: Strub bar is a rail-like section, about 40 % of a 50 kg/m rail", **POS)
    rack_inertia_lateral_m4: float = param(2.0e-6, "m^4", "assumption: Strub bar lateral bending, rail-like section", **POS)
    rack_density_kg_per_m3: float = param(7850.0, "kg/m^3", "steel; the rack section area is mass per length / density "
                                          "(rotary inertia and shear area, used with beam_theory = timoshenko)", **POS)
    rack_poisson_ratio: float = param(0.3, "-", "steel (used with beam_theory = timoshenko)", low=0.0, high=0.499)
    rack_shear_coefficient_vertical: float = param(0.4, "-", "assumption: the Strub bar is a rail-like section: the rail's vertical value "
                                                   "(used with beam_theory = timoshenko)", low=0.0, high=1.0)
    rack_shear_coefficient_lateral: float = param(0.5, "-", "assumption: the Strub bar is a rail-like section: the rail's lateral value "
                                                  "(used with beam_theory = timoshenko)", low=0.0, high=1.0)
    rack_lateral_offset_m: float = param(0.0, "m", "Strub rack bar on the track centre line", low=-1.0, low_inclusive=True, high=1.0)
    rail_fastener_vertical_stiffness_n_per_m: float = param(8.0e7, "N/m", "paper Table 5 K_py (rail fastener vertical)", **POS)
    rail_fastener_vertical_damping_ns_per_m: float = param(1.5e5, "N s/m", "paper Table 5 C_py", **NONNEG)
    rail_fastener_lateral_stiffness_n_per_m: float = param(1.51e7, "N/m", "paper Table 5 K_ph", **POS)
    rail_fastener_lateral_damping_ns_per_m: float = param(7.5e4, "N s/m", "paper Table 5 C_ph", **NONNEG)
    rack_fastener_stiffness_n_per_m: float = param(1.51e7, "N/m", "paper Table 5 K_r (used vertically and laterally: assumption)", **POS)
    rack_fastener_damping_ns_per_m: float = param(7.5e4, "N s/m", "paper Table 5 C_r", **NONNEG)
    sleeper_mass_kg: float = param(250.0, "kg", ERRATA + ": about 250 kg", **POS)
    sleeper_roll_inertia_kg_m2: float = param(85.0, "kg m^2", "assumption: m L^2 / 12 for a 2 m sleeper of 250 kg", **POS)
    ballast_mass_kg: float = param(450.0, "kg", ERRATA + ": ballast pyramid mass per sleeper and side", **POS)
    ballast_vertical_stiffness_n_per_m: float = param(4.5e7, "N/m", "paper Table 5 K_by (per side)", **POS)
    ballast_vertical_damping_ns_per_m: float = param(1.52e5, "N s/m", "paper Table 5 C_by", **NONNEG)
    ballast_lateral_stiffness_n_per_m: float = param(3.0e7, "N/m", "paper Table 5 K_bh (sleeper lateral to ground)", **POS)
    ballast_lateral_damping_ns_per_m: float = param(1.02e5, "N s/m", "paper Table 5 C_bh", **NONNEG)
    roadbed_stiffness_n_per_m: float = param(6.5e7, "N/m", "assumption: subgrade stiffness per ballast mass of Zhai's ballasted-track "
                                             "model (Zhai, Wang & Lin, J. Sound Vib. 270, 2004; Zhai, Vehicle-Track Coupled Dynamics, 2020: "
                                             "K_f = 6.5e7 N/m with C_f = 3.12e4 N s/m), whose damping the paper's Table 5 gives as C_fy; Table 5 K_fy = 1.5e9 N/m "
                                             "(the paper set) clamps the ballast masses (a 295 Hz mode instead of about 80 Hz)", **POS)
    roadbed_damping_ns_per_m: float = param(3.12e4, "N s/m", "paper Table 5 C_fy (Zhai's subgrade damping)", **NONNEG)
    ballast_shear_stiffness_n_per_m: float = param(7.8e7, "N/m", "paper Table 5 K_w (between neighbouring ballast masses)", **POS)
    ballast_shear_damping_ns_per_m: float = param(8.0e4, "N s/m", "paper Table 5 C_w", **NONNEG)
    # --- longitudinal rack bar (docs/model.md, "Vehicle links and drive line")
    rack_longitudinal_model: str = param("segments", "", "rackfem: the rack as rigid bars, each with one longitudinal "
                                         "coordinate on its fasteners' longitudinal springs; rigid: an axially rigid, "
                                         "immovable rack (the model before the fastening compliance)",
                                         choices=("segments", "rigid"), doc="longitudinal model of the rack bar")
    rack_bar_length_m: float = param(3.0, "m", "assumption: Strub rack bars are a few metres long and joined with gaps "
                                     "(no longitudinal continuity); 3 m = 5 sleeper bays of 0.6 m", low=0.05, high=30.0)
    rack_fastener_longitudinal_stiffness_n_per_m: float = param(2.0e8, "N/m", "assumption: middle of the 1e8-3e8 N/m per "
                                                                "fastener commonly used for the longitudinal stiffness of a "
                                                                "fastening in vehicle-track models (no rack-specific "
                                                                "measurement found); one fastener per sleeper; the sleepers "
                                                                "taken as longitudinally fixed", **POS)
    rack_fastener_longitudinal_damping_ns_per_m: float = param(1.0e4, "N s/m", "assumption: about 8 % of critical for the "
                                                               "bar mode (105 kg on 5 x 2e8 N/m, 490 Hz)", **NONNEG)

    # --- alignment (docs/model.md, "Track alignment"; rackfem.track.alignment): the profile is used (gravity), one steady curve
    alignment: list = param([], "", "rackfem: none, a straight track at gradient_permille (the simulated track)", table=True,
                            doc="plan and profile segments ([[track.alignment]]: type = straight | transition | curve | "
                                "gradient | vertical_curve, length_m, radius_m, cant_m, gauge_widening_m, gradient_permille, ...); "
                                "validated; the profile sets the gravity along the run (docs/model.md, 'Gradient changes'), "
                                "the plan: steady curves, transitions and curve entries (docs/model.md, 'Curves', 'Curve transitions')")
    alignment_file: str = param("", "", "rackfem: none", path=True,
                                doc="the alignment as a CSV file: a header of the same keys with start_m, one segment per line")
    min_curve_radius_m: float = param(60.0, "m", "assumption: the order of the tightest curves of metre-gauge mountain rack "
                                      "lines (60-80 m, from memory of Swiss lines, not checked against published line data here; no radius of the "
                                      "Ziyang line was found); EN 13803 applies "
                                      "to 1435 mm and wider gauges only", **POS,
                                      doc="smallest admissible plan radius of an alignment curve")
    max_cant_m: float = param(0.11, "m", "assumption: EN 13803's 160 mm cant limit for ballasted 1435 mm track (rail centres "
                              "1.5 m) at the same cant angle on the metre-gauge rail centres: 160 x 1.07 / 1.5 = 114 mm, "
                              "rounded down", low=0.0, low_inclusive=True, high=0.3, doc="largest admissible cant")
    rail_centre_distance_m: float = param(1.07, "m", "metre gauge plus the 70 mm head of the CHN50-like rail (the rail crowns "
                                          "0.535 m from the centre line, rackfem.vehicle.layout.nominal_contact_lateral_m); "
                                          "EN 13803 uses 1.5 m for 1435 mm", **POS,
                                          doc="s_0: converts cant to the cant angle asin(h / s_0)")

    @property
    def gradient_rad(self) -> float:
        """Gradient angle theta = atan(gradient / 1000)."""
        return math.atan(self.gradient_permille / 1000.0)


@dataclass(frozen=True)
class VehicleParameters:
    """Car body, two bogies, four wheelsets, one traction pinion (paper Tables 3, 4; errata)."""

    carbody_mass_kg: float = param(32000.0, "kg", ERRATA + ": about 32 t (Table 4 masses are a copy error)", **POS)
    carbody_inertia_x_kg_m2: float = param(4.658e4, "kg m^2", "paper Table 4 I_cx", **POS)
    carbody_inertia_y_kg_m2: float = param(1.213e6, "kg m^2", "paper Table 4 I_cy", **POS)
    carbody_inertia_z_kg_m2: float = param(1.203e6, "kg m^2", ERRATA + ": Table 4 I_cz = 1.203e4 read as 1.203e6", **POS)
    carbody_com_height_m: float = param(1.7, "m", "assumption: above top of rail, typical metre-gauge car", **POS)
    bogie_mass_kg: float = param(3500.0, "kg", ERRATA + ": about 3.5 t", **POS)
    bogie_inertia_x_kg_m2: float = param(2.5e3, "kg m^2", "paper Table 4 I_tx", **POS)
    bogie_inertia_y_kg_m2: float = param(2.8e3, "kg m^2", "assumption: a 3.5 t frame of a 2.4 m wheelbase bogie: a uniform box 3.2 m "
                                         "long (wheelbase plus the axle boxes) and 0.5 m high has m (L^2 + H^2) / 12 = 3060 kg m^2, "
                                         "about 10 % less with the transom and drive near the centre: 2800; paper Table 4 I_ty = 1600 "
                                         "(the paper set) is below the frame's own estimate", **POS)
    bogie_inertia_z_kg_m2: float = param(4.0e3, "kg m^2", "assumption: the same frame 3.2 m long and 2.0 m wide: m (L^2 + W^2) / 12 "
                                         "= 4150 kg m^2, about 4000 with the mass near the centre; paper Table 4 I_tz = 3000 (the "
                                         "paper set)", **POS)
    bogie_com_height_m: float = param(0.6, "m", "assumption: above top of rail", **POS)
    wheelset_mass_kg: float = param(1200.0, "kg", ERRATA + ": about 1.2 t", **POS)
    wheelset_inertia_x_kg_m2: float = param(480.0, "kg m^2", "assumption: an axisymmetric wheelset (roll = yaw inertia); the Manchester "
                                            "benchmark wheelset (1813 kg, I_x = I_z = 1120 kg m^2 at 1435 mm gauge; Iwnicki, Vehicle System "
                                            "Dynamics 30, 1998) scaled by mass "
                                            "and gauge^2 to 1.2 t and 1000 mm gives 1120 x 1200/1813 x (1.0/1.435)^2 = 360 kg m^2, plus two "
                                            "110 kg axle boxes at the 0.75 m journals (124 kg m^2): 484, rounded to 480. Paper Table 4 "
                                            "I_wx = 550 with I_wz = 750 violates the triangle inequality (550 + 66.68 < 750)", **POS)
    wheelset_inertia_y_kg_m2: float = param(66.68, "kg m^2", "paper Table 4 I_wy (spin axis)", **POS)
    wheelset_inertia_z_kg_m2: float = param(480.0, "kg m^2", "assumption: equal to wheelset_inertia_x_kg_m2 (axisymmetric wheelset; a "
                                            "difference would turn with the spin and pulse the roll and yaw inertia at twice the wheel "
                                            "rotation); paper Table 4 I_wz = 750 is physically impossible beside I_wy = 66.68", **POS)
    pinion_mass_kg: float = param(500.0, "kg", ERRATA + ": pinion (about 242 kg steel) plus hub, sleeve and drive gear", **POS)
    pinion_inertia_y_kg_m2: float = param(105.6, "kg m^2", "paper Table 4 I_my (spin axis)", **POS)
    pinion_inertia_xz_kg_m2: float = param(60.0, "kg m^2", "assumption: transverse inertia of the pinion assembly", **POS)
    pinion_bogie: int = param(1, "-", "rackfem convention: bogie 1 is the uphill bogie and carries the pinion", low=1, low_inclusive=True, high=2)
    pinion_offset_x_m: float = param(0.0, "m", "assumption: pinion axle at the bogie centre, between its wheelsets", low=-2.0, low_inclusive=True, high=2.0)
    bogie_spacing_m: float = param(14.0, "m", "assumption: the car-body pitch inertia implies a body of about 21 m (a uniform "
                                   "body: L = sqrt(12 I_cy / m) = sqrt(12 x 1.213e6 / 32000) = 21.3 m); bogie centres are typically "
                                   "about two thirds of the body length apart (13-14 m on 20-21 m cars): 14 m. The paper does not "
                                   "give it (11 m, the former assumption, belongs to a 16-17 m car)", **POS)
    wheelbase_m: float = param(2.4, "m", "assumption: rack bogie wheelbase, room for the pinion between the wheelsets", **POS)
    primary_lateral_half_spacing_m: float = param(0.75, "m", "assumption: journal boxes outside the wheels at 1000 mm gauge", **POS)
    secondary_lateral_half_spacing_m: float = param(0.9, "m", "assumption", **POS)
    secondary_height_m: float = param(0.9, "m", "assumption: secondary suspension seat above top of rail", **POS)
    primary_longitudinal_stiffness_n_per_m: float = param(1.01e7, "N/m", "paper Table 3 K_px", **POS)
    primary_lateral_stiffness_n_per_m: float = param(1.27e7, "N/m", "paper Table 3 K_py", **POS)
    primary_vertical_stiffness_n_per_m: float = param(1.2e6, "N/m", "assumption: 1.2 MN/m per axle box, the primary vertical stiffness of the Manchester benchmark passen"
                                                       "ger bogie (Iwnicki, Vehicle System Dynamics 30, 1998), 37 mm static deflection; paper Table 3 K_pz ="
                                                       " 8.6e7 (the paper set) is 70 times stiffer and, with the pinion on its wheelset, not needed for the "
                                                       "pinion height: on a real track it unloads wheels by some 48 kN per mm of twist (wheels lose contact 17-22 % of the time on FRA class 6)", **POS)
    primary_longitudinal_damping_ns_per_m: float = param(9.4e3, "N s/m", "assumption: 5 % of critical on the bogie quarter mass "
                                                         "(2 x 0.05 x sqrt(K_px x 875 kg)), the damping of rubber-metal primary "
                                                         "springs of loss factor about 0.1; paper Table 3 C_px = 1010 = K_px x 1e-4 "
                                                         "(the paper set) looks like a misprint", **NONNEG)
    primary_lateral_damping_ns_per_m: float = param(1.05e4, "N s/m", "assumption: 5 % of critical on the bogie quarter mass "
                                                    "(2 x 0.05 x sqrt(K_py x 875 kg)), rubber-metal primary springs of loss factor "
                                                    "about 0.1; paper Table 3 C_py = 1270 = K_py x 1e-4 (the paper set)", **NONNEG)
    primary_vertical_damping_ns_per_m: float = param(3.2e3, "N s/m", "assumption: 5 % of critical on the bogie quarter mass (2 x 0.05 x sqrt(K_pz x 875 kg) = 3.2e3), the "
                                                     "rule of the other primary dampers (the Manchester benchmark bogie has 4 kN s/m, Iwnicki 1998); paper"
                                                     " Table 3 C_pz = 1270 (the paper set) is 0.2 % of critical on its 86 MN/m spring", **NONNEG)
    secondary_longitudinal_stiffness_n_per_m: float = param(9.0e5, "N/m", "paper Table 3 K_sx", **POS)
    secondary_lateral_stiffness_n_per_m: float = param(9.0e5, "N/m", "paper Table 3 K_sy", **POS)
    secondary_vertical_stiffness_n_per_m: float = param(2.05e5, "N/m", "paper Table 3 K_sz", **POS)
    secondary_longitudinal_damping_ns_per_m: float = param(5.0e4, "N s/m", "paper Table 3 C_sx", **NONNEG)
    secondary_lateral_damping_ns_per_m: float = param(7.2e4, "N s/m", "paper Table 3 C_sy", **NONNEG)
    secondary_vertical_damping_ns_per_m: float = param(3.6e4, "N s/m", "paper Table 3 C_sz", **NONNEG)
    resistance_a_n_per_t: float = param(15.0, "N/t", "assumption: Davis constant term, 1.5 daN/t rolling resistance of a rack car", **NONNEG)
    resistance_b_n_s_per_m_t: float = param(0.0, "N s/(m t)", "assumption: speed-proportional Davis term neglected at <= 35 km/h", **NONNEG)
    resistance_c_n_s2_per_m2: float = param(0.0, "N s^2/m^2", "assumption: aerodynamic drag neglected at <= 35 km/h", **NONNEG)
    # --- links between the bodies: traction rod, secondary damper end bushes, drive line (docs/model.md)
    traction_link: str = param("rod", "", "rackfem: a traction rod between car body and each bogie carries the traction "
                               "(real rack cars have a traction rod or centre pivot); none: only the secondary springs "
                               "(the paper's model, 2.9 cm of longitudinal deflection under the 52 kN)", choices=("rod", "none"),
                               doc="longitudinal link between car body and bogie")
    traction_rod_stiffness_n_per_m: float = param(1.0e7, "N/m", "assumption: one traction rod with two rubber end bushes per bogie; "
                                                  "rod bushes of bogie vehicles are typically 5-20 MN/m longitudinally, so the 52 kN of "
                                                  "traction deflect the rod by about 4 mm", **POS)
    traction_rod_damping_ns_per_m: float = param(2.0e4, "N s/m", "assumption: rubber bush hysteresis, loss factor about 0.1 "
                                                 "at the 4-5 Hz car-body surge mode (c = eta k / omega)", **NONNEG)
    traction_rod_height_m: float = param(0.6, "m", "assumption: the rod acts at the bogie centre-of-mass height above the rail top "
                                         "(low traction link)", **POS)
    secondary_damper_model: str = param("maxwell", "", "rackfem: the vertical and lateral secondary dampers in series with their end "
                                        "bushes (Maxwell element, docs/model.md); dashpot: ideal dashpots (the paper's model)",
                                        choices=("maxwell", "dashpot"), doc="secondary vertical and lateral damper model")
    secondary_damper_bush_stiffness_n_per_m: float = param(6.0e6, "N/m", "assumption: series stiffness of a hydraulic damper with "
                                                           "its two rubber end bushes, of order 5-10 MN/m; with C_sz = 3.6e4 N s/m the "
                                                           "damper stops working above k / (2 pi c) = 27 Hz", **POS)
    pinion_mount: str = param("wheelset", "", "paper Sec. 2.1.2: the pinion sits on a wheelset on a rotating pair (unsprung), "
                              "driven from the bogie through the drive line; bogie: the pinion locked to the bogie frame at its "
                              "centre with a prescribed angle (a simplified mount, kept for comparison)",
                              choices=("wheelset", "bogie"), doc="what carries the pinion")
    pinion_wheelset: int = param(2, "-", "assumption: the inner wheelset of the pinion bogie (nearer the car centre) carries the "
                                 "pinion; must belong to vehicle.pinion_bogie (1, 2 on bogie 1; 3, 4 on bogie 2)",
                                 low=1, low_inclusive=True, high=4)
    pinion_count: int = param(1, "-", "the paper's car: one traction pinion; 2: a rack locomotive with a pinion on each wheelset of "
                              "the pinion bogie (pinion 2 on the wheelset that is not vehicle.pinion_wheelset), each with its own "
                              "drive line, both engaging the same rack (pinion_mount = 'wheelset')", low=1, low_inclusive=True, high=2,
                              doc="number of traction pinions on the pinion bogie")
    drive_line_torsional_stiffness_n_m_per_rad: float = param(5.0e6, "N m/rad", "assumption, referred to the pinion: a flexible "
                                                              "motor coupling of 1e5-1e6 N m/rad times the square of a 5-6 reduction "
                                                              "gear ratio (2.5e6-3.6e7) in series with the pinion shaft (G J / L "
                                                              "of a 150 mm, 0.5 m shaft: 8e6); the static traction torque of 19 kN m "
                                                              "twists it by 4 mrad", **POS)
    drive_line_torsional_damping_n_m_s_per_rad: float = param(2.3e3, "N m s/rad", "assumption: 5 % of critical for the pinion "
                                                              "inertia on the drive-line stiffness (2 zeta sqrt(k I_y))", **NONNEG)

    @property
    def total_mass_kg(self) -> float:
        """Mass of car body, bogies, wheelsets and pinions."""
        return self.carbody_mass_kg + 2 * self.bogie_mass_kg + 4 * self.wheelset_mass_kg + self.pinion_count * self.pinion_mass_kg


@dataclass(frozen=True)
class RackParameters:
    """Strub pinion and rack (paper Table 1)."""

    pitch_m: float = param(0.1, "m", "paper Table 1: module 100/pi mm", **POS)
    pressure_angle_deg: float = param(math.degrees(math.atan(0.25)), "deg", "paper Table 1: arctan(1/4)", low=5.0, high=30.0)
    pinion_teeth: int = param(22, "-", "paper Table 1", low=8, low_inclusive=True, high=200)
    pinion_face_width_m: float = param(0.086, "m", "paper Table 1: 86 mm", **POS)
    rack_face_width_m: float = param(0.060, "m", "paper Table 1: 60 mm", **POS)
    pinion_addendum_coefficient: float = param(0.7, "-", "paper Table 1", **POS)
    rack_addendum_coefficient: float = param(0.7, "-", "paper Table 1", **POS)
    pinion_clearance_coefficient: float = param(0.25, "-", "paper Table 1", **NONNEG)
    rack_clearance_coefficient: float = param(0.5, "-", "paper Table 1", **NONNEG)
    young_modulus_pa: float = param(2.06e11, "Pa", "steel", **POS)
    poisson_ratio: float = param(0.3, "-", "steel", low=0.0, high=0.499)
    backlash_m: float = param(0.5e-3, "m", "assumption: circumferential backlash of a new Strub pair", **NONNEG)
    mesh_damping_ratio: float = param(0.07, "-", "assumption: typical gear mesh damping ratio 0.03-0.17", **NONNEG)


@dataclass(frozen=True)
class ContactParameters:
    """Wheel-rail contact: Hertz normal, creep tangential, conical tread with flange."""

    wheel_radius_m: float = param(0.38, "m", ERRATA + ": running diameter 760 mm", **POS)
    wheel_transverse_radius_m: float = param(math.inf, "m", "conical tread: straight generatrix (inf)", **POS)
    rail_head_radius_m: float = param(0.3, "m", "assumption: CHN50 rail crown radius 300 mm", **POS)
    young_modulus_pa: float = param(2.06e11, "Pa", "steel wheel and rail", **POS)
    poisson_ratio: float = param(0.28, "-", "steel", low=0.0, high=0.499)
    friction_coefficient: float = param(0.3, "-", "assumption: dry rail", **POS)
    conicity: float = param(0.05, "-", "assumption: 1:20 conical tread", low=0.0, low_inclusive=True, high=0.5)
    flange_clearance_m: float = param(0.009, "m", "assumption: lateral play to flange contact, metre gauge", **POS)
    flange_angle_deg: float = param(70.0, "deg", "assumption: typical flange angle", low=45.0, high=89.0)
    contact_damping_ns_per_m: float = param(5.5e4, "N s/m", "assumption: Hunt-Crossley damping N = C_H d^1.5 (1 + alpha d_dot) with "
                                            "alpha = this value / the static wheel load Q0 (M g cos(theta) / 8 = 54 kN), i.e. this viscous "
                                            "coefficient at Q0; 5.5e4 N s/m (alpha = 1.02 s/m, close to the 1 s/m of the contact law's "
                                            "own default, with which the staggered coupling is stable at h = 1e-4 s) is 3.4 % of critical "
                                            "for the 600 kg unsprung mass per wheel on the 1.1e9 N/m Hertz tangent stiffness at Q0", **NONNEG)
    rail_velocity_relaxation_length_m: float = param(0.1, "m", "rackfem: the lateral creepage is relative to the rail; the rail's lateral "
                                                     "velocity enters it through a first-order lag over this rolling distance (time "
                                                     "constant L / V), which makes the rail's part a spring G a b C22 / L in series with "
                                                     "the creep damper, acting explicitly on the rail's small effective lateral mass (about "
                                                     "13 kg at the 1e-4 s step scale): measured at 20 km/h, L = 10 mm (the contact length "
                                                     "2a, the physical relaxation length) grows unstable within 0.5 s, 0.1 m is stable; so "
                                                     "the rail's lateral motion below V / (2 pi L) (9 Hz at 20 km/h) enters the creepage",
                                                     low=1e-4, high=10.0)
    creep_model: str = param("polach", "", "docs/paper.md: Kalker linear with saturation", choices=creep_laws.names(), renamed=creep_laws.RENAMED)
    profile: str = param("conical", "", "rackfem default: conical tread with flange (conicity, flange_*, rail_head_radius_m, wheel_transverse_radius_m); s1002: the S1002 wheel (radius wheel_radius_m at the tape circle); measured: the wheel of wheel_profile_file; both on the rail of rail_profile_file (default a 54E1-like head) at track.gauge_m, back_to_back_m and rail_inclination through the contact-point table of rackfem/contact/geometry.py, which ignores the conical fields", choices=("conical", "s1002", "measured"))
    wheel_profile_file: str = param("", "", "rackfem: none (profile = measured needs one)", path=True,
                                    doc="measured wheel profile: SIMPACK .prw or CSV (lateral, vertical in mm; lateral + towards the field side, vertical + down, 0 at the tape circle)")
    wheel_flange_back_position_m: float = param(-0.070, "m", "S1002 / EN 13715: flange back 70 mm from the tape circle", low=-0.2, high=0.0,
                                                doc="lateral position of the flange back (inner face) in the wheel profile file's coordinates")
    rail_profile_file: str = param("", "", "rackfem: the built-in 54E1-like head", path=True,
                                   doc="measured rail profile: SIMPACK .prr or CSV (mm; lateral + field side, vertical + down); a pre-canted profile needs rail_inclination = inf")
    back_to_back_m: float = param(0.925, "m", "assumption: metre-gauge back-to-back giving the 10 mm free play of standard gauge (1000 - 925 - 2 x 32.5 mm)", **POS)
    rail_inclination: float = param(40.0, "-", "assumption: 1:40 rail cant (German and Chinese practice); inf: upright or pre-canted profile", low=5.0,
                                    doc="rail cant towards the track centre as 1:n, given as n")


@dataclass(frozen=True)
class SolverParameters:
    """Time integration and the two-stage procedure."""

    time_step_s: float = param(1.0e-4, "s", "docs/performance.md: h = 1e-4 s stable with the contact predictor", low=1e-7, high=1e-2)
    equilibrium_duration_s: float = param(0.6, "s", "stage 1 (pinion locked): long enough for the suspensions to settle", **POS)
    equilibrium_residual_tolerance: float = param(1e-3, "-", "stage 1 must settle: relative residual of the load balance", **POS)
    run_in_s: float = param(0.2, "s", "rackfem: running time after the start of stage 2 that analyses skip (creep and mesh transients)", **NONNEG)
    newton_relative_tolerance: float = param(1e-4, "-", "docs/performance.md: 1e-8 failed; 1e-4 with the vehicle", **POS)
    spectral_radius: float = param(0.8, "-", "GeneralizedAlpha numerical damping of high track modes", low=0.0, low_inclusive=True, high=1.0)
    sample_rate_hz: float = param(5000.0, "Hz", "sensors at 5 kHz: 0-500 Hz analysis band with margin", **POS)
    stage1_method: str = param("static", "", "rackfem: Newton on the static balance (pinion locked), then a short dynamic settle; "
                               "'dynamic' integrates stage 1 for equilibrium_duration_s", choices=("static", "dynamic"))
    run_in_max_s: float = param(1.0, "s", "rackfem: longest run-in (the car-body pitch swing of a 0.7 Hz, 0.5 s decay "
                                "start would need about 1 s; capped further by the track length)", **NONNEG)
    run_in_pitch_rate_rad_per_s: float = param(2.0e-5, "rad/s", "rackfem: run-in ends when the car-body pitch rate stays below "
                                               "this for 0.2 s; 2e-5 rad/s at 0.7 Hz is 5e-4 m/s^2 vertical over the "
                                               "bogie pivots (5.5 m from the centre), far below ride levels", **POS)
    coupling: str = param("staggered", "", "rackfem: staggered contact and mesh forces (needs h = 1e-4 s); 'linearised' puts "
                          "their normal stiffness and damping into the implicit system (rigid bodies only; "
                          "rackfem.simulation.implicit)", choices=("staggered", "linearised"))
    settle_duration_s: float = param(0.05, "s", "rackfem: dynamic settle after the static solve (the staggered contact law's "
                                     "own equilibrium; 500 steps at h = 1e-4 s)", **POS)
    contact_predictor: str = param("half_step", "", "docs/performance.md, 'Contact predictor': the staggered contact and mesh "
                                   "forces of a step at delta + (h/2) delta_dot ('half_step'); 'taylor' predicts the mesh "
                                   "side (pinion, spin, rack bars, pinion modes) to the end of the step (flagged by the numerical chatter check "
                                   "on the default run: not for results), "
                                   "q + h q_dot + (h^2/2) q_ddot; 'mesh_full_step': the mesh law at delta + h delta_dot",
                                   choices=("half_step", "taylor", "mesh_full_step"))


@dataclass(frozen=True)
class FlexParameters:
    """Rigid or flexible (Craig-Bampton) wheelsets and pinion."""

    wheelsets: str = param("rigid", "", "rackfem default: rigid; paper uses flexible FE bodies", choices=("rigid", "flexible"))
    pinion: str = param("rigid", "", "rackfem default: rigid; paper uses a flexible FE body", choices=("rigid", "flexible"))
    mesh_level: str = param("coarse", "", "refinement level of meshes/", choices=MESH_LEVELS)
    wheelset_mesh_file: str = param("", "", "rackfem: none (the generated wheelset mesh at mesh_level)", path=True,
                                    doc="user's wheelset FE mesh: npz of 'rackfem mesh import' (or an Abaqus .inp) in metres, "
                                        "axle along y, z up, origin at the axle centre, with node sets journal_left, "
                                        "journal_right (RBE2 interfaces) and tread_left, tread_right (contact-circle load "
                                        "sets; left at y > 0 or y < 0, opposite to right); overrides mesh_level for the wheelsets")
    eigenmodes: int = param(30, "-", "at most this many free-free wheelset modes below cutoff_hz (the coarse basis has 30)", low=0, low_inclusive=True, high=200)
    cutoff_hz: float = param(6000.0, "Hz", "keeps all 30 free-free modes of the coarse wheelset basis (up to 5.6 kHz): 3.9 % RMS "
                             "against the native FFRF body in a step test, against 21 % with the 15 modes below 1000 Hz, at "
                             "the same cost and stable at 20-35 km/h (tests/flex/test_modal_body.py)", **POS,
                             doc="highest free-free wheelset mode kept")
    pinion_cutoff_hz: float = param(1500.0, "Hz", "the clamped-bore pinion's first in-plane tooth mode is at 1224.5 Hz "
                                    "(below it only web modes); modes above 1.6 kHz destabilise the staggered mesh at h = 1e-4 s "
                                    "(tests/flex/test_flex_pinion.py)", **POS, doc="highest fixed-bore pinion mode kept")
    journal_coupling: bool = param(True, "-", "rackfem: the journal overhang is only about 20x stiffer than the longitudinal and "
                                   "lateral primary springs; two-way matches the native FFRF body within 0.2 % where one-way is "
                                   "3.7 % off (tests/flex/test_flex_coupling.py)",
                                   doc="flexible wheelsets: the primary springs act on the elastic journal (two-way coupling)")
    elastic_creepage: bool = param(False, "-", "rackfem: off by default: the linear (steady-state) creep law then overdamps the "
                                   "first bending pair through its lateral tread motion (damping ratio 1-10 at 20 km/h) and the "
                                   "wheel-load peak near 130 Hz vanishes; without contact relaxation at 100-500 Hz that is not "
                                   "established (docs/model.md)",
                                   doc="flexible wheelsets: the elastic tread velocity enters the longitudinal and lateral "
                                       "creepages of the running stage (implicit modal creep damper)")


@dataclass(frozen=True)
class StudyParameters:
    """Simulation campaign and OTPA settings (paper Sec. 3.2; analysis choices in docs/interface.md, ``## summary.json``)."""

    training_speeds_kmh: list = param([15.0, 17.5, 22.5, 27.5, 32.5, 35.0], "km/h", "paper Sec. 3.2.2", **POS)
    validation_speeds_kmh: list = param([20.0, 30.0], "km/h", "paper Sec. 3.2.2: rated and limit speed", **POS)
    duration_s: float = param(10.0, "s", "rackfem: 10 s records give 19 half-overlapping 1 s segments per run (1 Hz lines)", **POS)
    start_position_m: float = param(8.0, "m", "first (uphill) wheelset position along the track at rest; leaves room for the run", **POS)
    frequency_resolution_hz: float = param(1.0, "Hz", "rackfem: 1 Hz lines resolve the car-body response above 3 Hz; segment length 1 / resolution",
                                           low=0.01, low_inclusive=True, high=50.0)
    overlap: float = param(0.5, "-", "segment overlap fraction", low=0.0, low_inclusive=True, high=0.95)
    window: str = param("hann", "", "scipy.signal window name", choices=("hann", "hamming", "blackman", "boxcar", "flattop"))
    truncation: str = param("cv", "", "rackfem: chosen by leave-one-condition-out synthesis error among truncation_candidates",
                            doc="cv (cross-validated), pareto80 (pareto<P>), none, an integer, or rel:THRESHOLD")
    truncation_candidates: str = param("pareto80, 1, 2, 3, none, rel:1e-2, rel:1e-3", "",
                                       "rackfem: the paper's Pareto rule, fixed ranks, none and relative thresholds",
                                       doc="comma-separated truncation rules compared when truncation = cv")
    band_low_hz: float = param(3.0, "Hz", "rackfem: excludes 0 Hz and starts 3 lines up (window leakage of the mean); paper: 0-500 Hz", **POS)
    band_high_hz: float = param(500.0, "Hz", "paper: analysis band 0-500 Hz", **POS)
    seed: int = param(0, "-", "rackfem: study seed; each run draws its own excitation seed from it, its role and its speed",
                      low=0, low_inclusive=True, high=2**31 - 1)

    def truncation_rules(self) -> list[str]:
        """The candidate rules of ``truncation_candidates`` as texts."""
        return [t.strip() for t in self.truncation_candidates.split(",")]

    def check(self, origin: str, sample_rate_hz: float) -> None:
        """Checks of the analysis settings against each other and the sample rate.

        Raises
        ------
        ScenarioError
            A truncation rule that is not known, a segment shorter than 16 samples, or an
            analysis band that starts less than 3 lines above 0 Hz.
        """
        from rackfem.analysis.otpa import OtpaInputError, parse_truncation_text

        rules = [self.truncation] if self.truncation != "cv" else []
        for key, texts in (("study.truncation", rules), ("study.truncation_candidates", self.truncation_rules())):
            for text in texts:
                try:
                    parse_truncation_text(text)
                except OtpaInputError:
                    raise ScenarioError(f"expected {'cv, ' if key == 'study.truncation' else ''}pareto80 (pareto<P>), none, a positive "
                                        f"integer or rel:THRESHOLD, got '{text}'", origin, key) from None
        if sample_rate_hz / self.frequency_resolution_hz < 16:
            raise ScenarioError(f"expected at least 16 samples per segment (sample rate {sample_rate_hz:g} Hz), got "
                                f"{sample_rate_hz / self.frequency_resolution_hz:.1f}", origin, "study.frequency_resolution_hz")
        if self.band_low_hz < 3.0 * self.frequency_resolution_hz * (1 - 1e-9):
            raise ScenarioError(f"expected the analysis band to start at least 3 lines above 0 Hz "
                                f"(>= {3.0 * self.frequency_resolution_hz:g} Hz with {self.frequency_resolution_hz:g} Hz lines), "
                                f"got {self.band_low_hz:g} Hz", origin, "study.band_low_hz")


@dataclass(frozen=True)
class SweepParameters:
    """Axes of a parameter sweep (``rackfem sweep``): the cartesian product of the given values.

    Every axis is a text of comma-separated values (TOML lists cannot be empty, and an empty
    axis means "not swept": the scenario's own value is used). Each value is checked against the
    range of the parameter it sets when the sweep is expanded.
    """

    speeds_kmh: str = param("20, 30", "km/h", "paper Sec. 3.2.2: rated and limit speed",
                            doc="comma-separated running speeds of the sweep")
    gradient_permille: str = param("", "permille", "rackfem: not swept",
                                   doc="comma-separated values of track.gradient_permille; empty: not swept")
    carbody_mass_kg: str = param("", "kg", "rackfem: not swept",
                                 doc="comma-separated values of vehicle.carbody_mass_kg (car-body load); empty: not swept")
    mesh_level: str = param("", "", "rackfem: not swept",
                            doc="comma-separated values of flex.mesh_level (coarse, medium, fine, xfine); empty: not swept")
    rack_pitch_error_std_m: str = param("", "m", "rackfem: not swept",
                                        doc="comma-separated values of irregularity.rack_pitch_error_std_m (rack wear / manufacturing quality); empty: not swept")

    def __post_init__(self) -> None:
        for f in fields(self):
            text = getattr(self, f.name)
            items = [t.strip() for t in text.split(",")] if text.strip() else []
            if any(not t for t in items):
                raise ScenarioError(f"expected comma-separated values, got '{text}'", key=f"sweep.{f.name}")
            if f.name == "speeds_kmh" and not items:
                raise ScenarioError("expected at least one speed", key="sweep.speeds_kmh")
            if f.name == "mesh_level":
                bad = [t for t in items if t not in MESH_LEVELS]
                if bad:
                    raise ScenarioError(f"expected levels among {', '.join(MESH_LEVELS)}, got '{bad[0]}'", key="sweep.mesh_level")
                continue
            for t in items:
                try:
                    float(t)
                except ValueError:
                    raise ScenarioError(f"expected a number, got '{t}'", key=f"sweep.{f.name}") from None

    def axis(self, name: str) -> list:
        """The values of one axis (numbers, or level names for ``mesh_level``); empty if not swept."""
        text = getattr(self, name)
        items = [t.strip() for t in text.split(",")] if text.strip() else []
        return items if name == "mesh_level" else [float(t) for t in items]


@dataclass(frozen=True)
class IrregularityParameters:
    """Excitations of the track, rack and wheels (docs/model.md, section Excitation).

    The default is a realistic excitation of a 30 km/h ballasted mountain line, each part acting
    where it lives: long-wave geometry on rails and rack, rail roughness on the rail heads, wheel
    roughness on the treads, pitch errors on the rack teeth. The paper's smooth case is
    ``rackfem/data/paper.toml`` (``scenarios/paper_smooth.toml``).
    """

    track_spectrum: str = param("fra6", "", "assumption: FRA class 6 (Hamid & Yang 1981, as tabulated by Garg & Dukkipati 1984): "
                                "a rack line is kept to the geometry of fast lines, not of its 30 km/h speed class (class 2): the "
                                "rack engagement and the stiff rack bogies tolerate millimetres only; class 6 has 1.4 mm vertical "
                                "and 2.0 mm cross-level SD in 3-25 m (class 4: 5.7 / 4.5 mm) and 2.5 mm twist SD over the 2.4 m "
                                "bogie (class 4: 6.5 mm); docs/model.md, Excitation",
                                choices=("none", "fra1", "fra2", "fra3", "fra4", "fra5", "fra6", "german_low", "german_high"),
                                doc="PSD of the long-wave track geometry (US FRA classes 1-6, German low/high disturbance); it moves rails and rack")
    seed: int = param(0, "-", "rackfem: reproducible random phases; a study derives one seed per run (excitation.builder.run_seed)",
                      low=0, low_inclusive=True, high=2**31 - 1)
    track_components: str = param("vertical, alignment, cross_level, gauge", "", "rackfem: all four components of the spectrum",
                                  doc="comma-separated components of the long-wave geometry generated (vertical, alignment, cross_level, gauge)")
    wavelength_min_m: float = param(1.0, "m", "assumption: sleeper and ballast level cannot vary on less than about two sleeper bays "
                                    "(1.2 m); shorter wavelengths are rail-head roughness", **POS,
                                    doc="shortest long-wave geometry wavelength (= longest rail roughness wavelength)")
    wavelength_max_m: float = param(50.0, "m", "rackfem: longest wavelength (0.17 Hz at 30 km/h, below the car-body modes)", **POS)
    scale: float = param(1.0, "-", "amplitude factor on the long-wave spectrum", low=0.0, low_inclusive=True, high=100.0)
    vertical_csv: str = param("", "", "measured vertical profile (CSV: position m, value m); overrides the spectrum", path=True)
    alignment_csv: str = param("", "", "measured alignment (CSV: position m, value m)", path=True)
    rail_roughness: str = param("cnossos_average", "", "CNOSSOS-EU (Directive (EU) 2015/996 as amended by (EU) 2021/1226) Table G-1, "
                                "class M: the measured average of the EU network, normally maintained (a rack line's rails are not "
                                "acoustically ground); iso3095: the EN ISO 3095:2013 limit (class E, a test-track rail)",
                                choices=("none", "cnossos_average", "iso3095", "file"),
                                doc="one-third-octave rail-head roughness spectrum, independent on the left and right rail")
    rail_roughness_file: str = param("", "", "rackfem: none (rail_roughness = file needs one)", path=True,
                                     doc="user rail roughness spectrum: CSV rows wavelength_mm, level_dB re 1 um (one-third-octave centres)")
    rail_roughness_scale: float = param(1.0, "-", "amplitude factor on the rail roughness", low=0.0, low_inclusive=True, high=100.0)
    wheel_roughness: str = param("disc", "", "assumption: disc-braked wheels (a rack railcar brakes on discs and on the pinion, "
                                 "not on the treads); CNOSSOS-EU Table G-1 wheel roughness by brake type",
                                 choices=("none", "disc", "composite", "cast_iron", "file"),
                                 doc="one-third-octave wheel tread roughness spectrum, an independent periodic realisation per wheel")
    wheel_roughness_file: str = param("", "", "rackfem: none (wheel_roughness = file needs one)", path=True,
                                      doc="user wheel roughness spectrum: CSV rows wavelength_mm, level_dB re 1 um")
    wheel_roughness_scale: float = param(1.0, "-", "amplitude factor on the wheel roughness", low=0.0, low_inclusive=True, high=100.0)
    roughness_wavelength_min_m: float = param(0.008, "m", "rackfem: 8 mm reaches 500 Hz at 15 km/h, the slowest study speed", **POS,
                                              doc="shortest rail and wheel roughness wavelength")
    roughness_contact_filter: bool = param(True, "-", "CNOSSOS-EU Table G-2 contact filter, 50 kN wheel load, 680 mm wheel (the closest "
                                           "case to 55 kN, 760 mm): the contact patch averages roughness shorter than itself, "
                                           "which the point contact model does not",
                                           doc="apply the contact filter to the rail and wheel roughness")
    rack_pitch_error_std_m: float = param(2.4e-5, "m", "assumption: no published Strub rack tolerance found; single pitch deviation "
                                          "|f_pt| <= 0.1 mm (ISO 1328-1:2013 class 10 at module 31.8 mm and the 700 mm pinion) "
                                          "as 3 sigma of f_pt = e_k - e_(k-1): sigma_e = 0.1 mm / (3 sqrt 2) = 24 um",
                                          low=0.0, low_inclusive=True, high=0.01, doc="standard deviation of the tooth position errors")
    rack_joint_spacing_m: float = param(0.0, "m", "rackfem: no rack joints (0); Strub bars are typically 3-5 m", low=0.0, low_inclusive=True)
    rack_joint_step_m: float = param(0.0, "m", "tooth-position step at each rack joint", low=-0.01, low_inclusive=True, high=0.01)
    wheel_flat_wheel: int = param(0, "-", "wheel (1-8) carrying a flat; 0: none", low=0, low_inclusive=True, high=8)
    wheel_flat_length_m: float = param(0.0, "m", "flat length (depth L^2 / 16 R)", low=0.0, low_inclusive=True, high=0.2)
    polygon_wheel: int = param(0, "-", "wheel (1-8) with polygonal wear; 0: none", low=0, low_inclusive=True, high=8)
    polygon_order: int = param(0, "-", "polygon order (harmonics per revolution)", low=0, low_inclusive=True, high=60)
    polygon_amplitude_m: float = param(0.0, "m", "radius amplitude of the polygon", low=0.0, low_inclusive=True, high=0.005)

    def __post_init__(self) -> None:
        comps = [c.strip() for c in self.track_components.split(",") if c.strip()]
        bad = [c for c in comps if c not in ("vertical", "alignment", "cross_level", "gauge")]
        if bad or not comps:
            raise ScenarioError(f"expected comma-separated components among vertical, alignment, cross_level, gauge, got "
                                f"'{self.track_components}'", key="irregularity.track_components")

    @property
    def track_component_tuple(self) -> tuple[str, ...]:
        """The long-wave components to generate."""
        return tuple(c.strip() for c in self.track_components.split(",") if c.strip())


@dataclass(frozen=True)
class SafetyParameters:
    """Rack-specific running safety: inputs and acceptance limits (docs/model.md, "Rack-specific safety indices").

    Read by :func:`rackfem.analysis.rack_safety.rack_safety_indices`; not used by the simulation.
    """

    tooth_friction_coefficient: float = param(0.2, "-", "assumption: open-air rack teeth, sparingly greased and "
                                              "contaminated: between lubricated steel (about 0.1) and dry steel on steel "
                                              "(0.3, contact.friction_coefficient); friction lifts the pinion in the approach, "
                                              "so a higher value is the safe side", low=0.0, low_inclusive=True, high=1.0,
                                              doc="friction coefficient between pinion and rack teeth (climb-out lift)")
    hold_down_device_force_n: float = param(0.0, "N", "assumption: no hold-down device counted (the Strub rail-head clamp jaws "
                                            "of a vehicle are not described for the Ziyang car); 0 is the safe side", **NONNEG,
                                            doc="vertical hold-down capacity of rack clamps acting on the pinion's mount")
    min_climb_out_safety: float = param(1.67, "-", "assumption (no primary source for a required value found): the "
                                        "static-equilibrium check of EN 1990 Annex A1 (EQU: unfavourable variable action x 1.5, "
                                        "favourable permanent action x 0.9) applied to lift against hold-down: "
                                        "F_hold / F_lift >= 1.5 / 0.9 = 1.67", low=1.0, low_inclusive=True, high=10.0,
                                        doc="required climb-out safety F_hold / F_lift")
    min_contact_ratio: float = param(1.0, "-", "continuous meshing needs a contact ratio of at least 1 (e.g. Niemann & Winter, "
                                     "Maschinenelemente II, Sec. 21): the engagement limit is the depth at which the lifted "
                                     "pinion reaches it (15.2 mm of lift, 29.4 mm of engagement for the paper's Strub pair)",
                                     low=0.5, high=2.0, doc="contact ratio that defines the smallest admissible engagement depth")
    rack_rated_force_n: float = param(1.5e5, "N", "assumption: no published Strub rack rating found; a Lewis tooth-root estimate "
                                      "of the paper's rack tooth (60 mm face, root thickness p/2 + 2 h_f tan(alpha) = 69.1 mm, "
                                      "load at the tip 60.5 mm above the root: F_t = sigma b t^2 / (6 h K)) with 300 MPa allowable "
                                      "bending stress and a root stress-concentration factor K = 1.6 gives F_t = 148 kN, F_n = F_t / cos(alpha) = 153 kN: 150 kN", **POS,
                                      doc="rated normal tooth force of the rack")
    y_over_q_limit: float = param(0.8, "-", "EN 14363: (Y/Q)_2m limit of the on-track running safety for curve radii >= 250 m "
                                  "(2 m sliding mean of the 20 Hz low-passed forces)", **POS,
                                  doc="running-safety limit of the derailment quotient")
    nadal_friction_coefficient: float = param(0.36, "-", "EN 14363: flange friction of the Nadal limit (1.20 with a 70 deg "
                                              "flange angle, contact.flange_angle_deg)", low=0.0, low_inclusive=True, high=1.0,
                                              doc="flange friction in Nadal's limit")
    dq_over_q_limit: float = param(0.6, "-", "EN 14363: wheel unloading limit of the twisted-track test (quasi-static)", **POS,
                                   doc="wheel-unloading limit")


@dataclass(frozen=True)
class DriveParameters:
    """The drive and brake as a control input (:mod:`rackfem.simulation.drive`; docs/model.md, "Drive and brake control").

    ``prescribed_speed`` (default) prescribes the motor angle as before. ``torque`` and
    ``speed_control`` free the motor rotor (inertia ``motor_inertia_kg_m2`` referred to the pinion)
    and apply a torque to it: a table over time, or a PI speed controller. The emergency brake
    (any mode) ramps a friction torque up from a time or a distance and holds the train at rest.
    Direction of travel: the sign of ``track.gradient_permille``.
    """

    mode: str = param("prescribed_speed", "", "rackfem: the motor angle prescribed (v / pitch radius, the paper's running stage); "
                      "torque: a motor torque over time (torque_table_*); speed_control: a PI controller tracks speed_profile_* "
                      "within the torque limits; these two need vehicle.pinion_mount = 'wheelset' (the drive line)",
                      choices=("prescribed_speed", "torque", "speed_control"), doc="how the drive is controlled in stage 2")
    torque_input: str = param("tractive_force", "", "rackfem: torque_table_values as the tractive force at the pinion pitch circle "
                              "(N, T = r_pitch F) or as the pinion torque (N m)", choices=("tractive_force", "pinion_torque"),
                              doc="what torque_table_values hold")
    torque_table_times_s: list = param([0.0], "s", "rackfem: times from the start of stage 2, strictly increasing; linear "
                                       "interpolation, held constant outside", low=0.0, low_inclusive=True)
    torque_table_values: list = param([52443.0], "N or N m", "assumption: the gradient balance M g sin(theta) + R of the default "
                                      "car on 120 per mille (51.78 + 0.66 kN), the tractive force that keeps its speed; > 0 "
                                      "drives forward, < 0 brakes (electrodynamic brake)", doc="one value per torque_table_times_s")
    speed_profile_times_s: list = param([0.0], "s", "rackfem: times from the start of stage 2, strictly increasing; linear "
                                        "interpolation, held constant outside", low=0.0, low_inclusive=True)
    speed_profile_kmh: list = param([20.0], "km/h", "paper Sec. 3.2.2: the rated speed 20 km/h", low=0.0, low_inclusive=True, high=100.0,
                                    doc="one speed per speed_profile_times_s")
    speed_controller_bandwidth_hz: float = param(0.25, "Hz", "rackfem: 15 x below the lowest longitudinal mode of the car on "
                                                 "its links (car-body surge on the traction rods 3.8 Hz; pinion-bogie modes 12 and "
                                                 "27.5 Hz, docs/model.md), so the loop sees the car as one mass: measured on a speed "
                                                 "ramp, the car-body speed follows the rigid-car loop within 7 % of its peak tracking "
                                                 "error at 0.25 Hz, 31 % at 0.5 Hz (tests/simulation/test_drive.py); time constant 0.6 s",
                                                 low=0.0, high=5.0)
    speed_controller_damping_ratio: float = param(1.0, "-", "rackfem: critically damped loop (no overshoot after a speed step); "
                                                  "gains K_p = 2 zeta w M_eff r_p, K_i = w^2 M_eff r_p", low=0.0, high=5.0)
    max_traction_torque_n_m: float = param(31500.0, "N m", "assumption: a tractive force of 90 kN at the pitch circle (0.35 m): "
                                           "(90 - 52.4) kN / 47.7 t accelerates the default car at 0.8 m/s^2 on 120 per mille, the "
                                           "order of rack railcar starting accelerations", **POS)
    max_brake_torque_n_m: float = param(31500.0, "N m", "assumption: the electrodynamic brake of the speed controller equal to "
                                        "the traction limit (90 kN at the pitch circle)", **POS)
    motor_inertia_kg_m2: float = param(90.0, "kg m^2", "assumption, referred to the pinion: the rotor of a 300-500 kW traction motor "
                                       "(2-4 kg m^2) plus the gear wheels, times the square of the 5-6 reduction ratio of the drive "
                                       "line (vehicle.drive_line_torsional_stiffness_n_m_per_rad): 3 kg m^2 x 5.5^2 = 90; 734 kg referred "
                                       "to the track (1.5 % of the train's effective mass)", **POS)
    emergency_brake_start_s: float = param(math.inf, "s", "rackfem: no emergency brake (inf); else the time from the start of "
                                           "stage 2 at which it is applied", low=0.0, low_inclusive=True)
    emergency_brake_start_distance_m: float = param(math.inf, "m", "rackfem: no emergency brake (inf); else the travelled "
                                                    "distance from the start of stage 2 at which it is applied (the first of "
                                                    "time and distance triggers)", low=0.0, low_inclusive=True)
    emergency_brake_torque_n_m: float = param(35000.0, "N m", "assumption: 100 kN at the pitch circle (0.35 m), the brake force that "
                                              "stops the default car from 30 km/h on 120 per mille downhill at about 1 m/s^2 "
                                              "((100 - 51.8 + 0.7) kN / 47.7 t)", **POS)
    emergency_brake_ramp_s: float = param(1.5, "s", "assumption: build-up time of a spring-applied pinion brake, of the order of 1-2 s "
                                          "(air brakes of passenger stock in position P build up in 3-5 s, UIC 540); the drive torque "
                                          "at the trigger fades out over the same time", low=0.0, low_inclusive=True, high=20.0)
    def check(self, scenario: "Scenario", origin: str | None) -> None:
        """Checks of the drive against each other and against the vehicle, rack and gradient.

        Raises
        ------
        ScenarioError
            Naming the key: tables of unequal length or not strictly increasing in time, a controlled
            mode or brake without the drive line (``vehicle.pinion_mount = "wheelset"``), a torque
            limit, table value or emergency brake torque whose tooth force at the pitch circle
            exceeds the tangential part of the rack's rated tooth force (``safety.rack_rated_force_n``), or an emergency brake that cannot hold the train
            on the gradient.
        """
        for times, values in (("torque_table_times_s", "torque_table_values"), ("speed_profile_times_s", "speed_profile_kmh")):
            t, val = getattr(self, times), getattr(self, values)
            if len(t) != len(val):
                raise ScenarioError(f"expected one value per time of drive.{times} ({len(t)}), got {len(val)}", origin,
                                    f"drive.{values}")
            if any(b <= a for a, b in zip(t[:-1], t[1:])):
                raise ScenarioError(f"expected strictly increasing times, got {list(t)}", origin, f"drive.{times}")
        wheelset = scenario.vehicle.pinion_mount == "wheelset"
        if self.mode != "prescribed_speed" and not wheelset:
            raise ScenarioError(f"drive.mode = '{self.mode}' acts on the motor of the drive line: it needs vehicle.pinion_mount = "
                                f"'wheelset'", origin, "drive.mode")
        r_p = scenario.rack.pinion_teeth * scenario.rack.pitch_m / (2.0 * math.pi)
        # the tangential part of the rated normal tooth force (one rating: safety.rack_rated_force_n)
        rated = scenario.safety.rack_rated_force_n * math.cos(math.radians(scenario.rack.pressure_angle_deg))
        for key in ("max_traction_torque_n_m", "max_brake_torque_n_m", "emergency_brake_torque_n_m"):
            torque = getattr(self, key)
            if torque / r_p > rated:
                raise ScenarioError(f"the tooth force {torque / r_p / 1e3:.1f} kN at the pitch circle ({torque:g} N m / {r_p:.4f} m) "
                                    f"exceeds the rack's rated force (safety.rack_rated_force_n, tangential part {rated / 1e3:.1f} kN)",
                                    origin, f"drive.{key}")
        peak = max(abs(x) for x in self.torque_table_values) / (1.0 if self.torque_input == "tractive_force" else r_p)
        if self.mode == "torque" and peak > rated:
            raise ScenarioError(f"the tooth force {peak / 1e3:.1f} kN at the pitch circle exceeds the rack's rated force "
                                f"(safety.rack_rated_force_n, tangential part {rated / 1e3:.1f} kN)", origin, "drive.torque_table_values")
        if math.isfinite(self.emergency_brake_start_s) or math.isfinite(self.emergency_brake_start_distance_m):
            key = "drive.emergency_brake_start_s" if math.isfinite(self.emergency_brake_start_s) else "drive.emergency_brake_start_distance_m"
            if not wheelset:
                raise ScenarioError("the emergency brake acts on the motor of the drive line: it needs vehicle.pinion_mount = "
                                    "'wheelset'", origin, key)
            hold = scenario.vehicle.total_mass_kg * 9.81 * abs(math.sin(scenario.track.gradient_rad))
            if self.emergency_brake_torque_n_m / r_p <= hold:
                raise ScenarioError(f"the emergency brake force {self.emergency_brake_torque_n_m / r_p / 1e3:.1f} kN at the pitch "
                                    f"circle cannot hold the train on the gradient (M g sin(theta) = {hold / 1e3:.1f} kN)", origin,
                                    "drive.emergency_brake_torque_n_m")


@dataclass(frozen=True)
class RackEntryParameters:
    """The rack entry: a sprung entry piece engaged from adhesion running (:mod:`rackfem.simulation.rack_entry`;
    docs/model.md, "Rack entry").

    Off by default (the pinion meshes from the start, as before). On: the train runs on adhesion (a
    PI speed controller's axle torque on ``adhesion_wheelsets``), the pinion turns ``speed_mismatch``
    faster than the rack-synchronous speed with no rack under it until it reaches the entry piece
    ``entry_chainage_m`` ahead of its start; the piece (``piece_*``) yields on its preloaded springs
    when a pinion tooth lands on a rack tooth top. Once a tooth is in a gap the motor slows to the
    synchronous speed and the adhesion torque fades out over ``handover_s``.
    """

    enabled: bool = param(False, "-", "rackfem: off, the pinion meshes from the start of the run (the paper's case)",
                          doc="simulate the rack entry")
    entry_chainage_m: float = param(2.5, "m", "rackfem: the start of the entry piece 2.5 m ahead of the pinion's position at the "
                                    "start of the run: past the run-in (0.2 s, 1.1 m at 20 km/h), and the 0.45 s before the "
                                    "arrival at 20 km/h hold a whole period of the train's 2 Hz surge for the adhesion check",
                                    **POS, doc="distance from the pinion's start position to the entry piece")
    piece_length_m: float = param(3.5, "m", "assumption: entry pieces of Strub and Abt lines are one short rack bar of about "
                                  "3-4 m; it must hold the ramp and the drift of the tooth phase to a gap "
                                  "(1.9 m at the default 2 % mismatch from a tooth top)", **POS, doc="length of the entry piece")
    ramp_length_m: float = param(1.0, "m", "assumption: the piece's front lowered by the working depth (44.6 mm), rising over "
                                 "1 m (peak slope 6.7 %): the pinion meets it with at most 0.37 m/s vertically at 20 km/h",
                                 **POS, doc="length of the entry ramp")
    piece_mass_kg: float = param(250.0, "kg", "assumption: 3.5 m of Strub rack (35 kg/m, track.rack_mass_per_length_kg_per_m) "
                                 "plus its spring frame (about 130 kg)", **POS)
    spring_stiffness_n_per_m: float = param(2.0e5, "N/m", "assumption: the piece pushed down by the whole working depth "
                                            "(44.6 mm) takes 8.9 kN above its preload, 24 kN in all, a quarter of the static "
                                            "load of the pinion's wheelset (about 108 kN): the pinion stays on the rails", **POS,
                                            doc="vertical stiffness of the piece's springs (all together)")
    spring_preload_n: float = param(15.0e3, "N", "assumption: above the vertical part of the traction tooth force on the default "
                                    "gradient (54 kN x sin(alpha) = 13.1 kN), so the loaded piece stays on its upper stop",
                                    **NONNEG, doc="preload pressing the piece up against its stop (net of its weight)")
    damping_ns_per_m: float = param(4.0e3, "N s/m", "assumption: damping ratio 0.28 of the piece on its springs "
                                    "(2 zeta sqrt(k m) = 2 x 0.28 x 7071), rubber-bushed spring guides", **NONNEG)
    stop_stiffness_n_per_m: float = param(1.0e8, "N/m", "assumption: a rubber-padded steel stop; the preload compresses it by "
                                          "0.15 mm; stable in the staggered coupling at h = 1e-4 s with the piece mass "
                                          "(omega h = 0.06)", **POS, doc="stiffness of the upper stop")
    tooth_top_stiffness_n_per_m: float = param(1.0e9, "N/m", "assumption: the order of the mesh stiffness (1.0e9 N/m, cycle "
                                               "mean); in series with the piece springs it changes the push-down force by "
                                               "2e-4", **POS, doc="stiffness of the pinion tip on a rack tooth top land")
    phase_offset: float = param(0.5, "-", "rackfem: the worst case, the arriving pinion tooth centred on a rack tooth top "
                                "(0: centred in a gap; fraction of a pitch, the tooth ahead of the gap centre)", low=0.0,
                                low_inclusive=True, high=0.999999, doc="tooth phase of the pinion at its arrival")
    speed_mismatch: float = param(0.02, "-", "assumption: the pinion motor runs 2 % above the rack-synchronous speed so that a "
                                  "tooth on a tooth top slides off within the piece (1 % would need 3.9 m)", low=-0.1,
                                  high=0.1, doc="relative pinion overspeed before the engagement (omega r_p / v - 1)")
    handover_s: float = param(3.0, "s", "rackfem: the load path changes from the four wheelsets to the pinion's wheelset, which "
                              "excites the train's surge on its links (about 2 Hz, 3 % damping, measured); over 3 s (6 "
                              "periods) the fade is quasi-static: the mean tooth force 0.2-1.2 s after it lies within 0.11 % of "
                              "the balance (G + R) / cos(alpha), 0.41 % after a 1 s fade (measured, 20 km/h, matched entry)",
                              **POS, doc="time over which the adhesion torque fades out and the motor synchronises")
    adhesion_wheelsets: list = param([1, 2, 3, 4], "-", "assumption: every wheelset driven by adhesion, as on a mixed "
                                     "adhesion-rack railcar; the friction used on 120 per mille is then (G + R) / (M g cos) = 0.12 "
                                     "of contact.friction_coefficient = 0.3", doc="wheelsets (numbers) driven on adhesion")

    def check(self, scenario: "Scenario", origin: str | None) -> None:
        """Checks of the entry against the rest of the scenario (only when ``enabled``).

        Raises
        ------
        ScenarioError
            Naming the key: a ramp not shorter than the piece, unknown or repeated adhesion wheelsets,
            a tooth phase that cannot reach a gap within the piece, or a model the entry does not
            support (linearised coupling, a pinion on the bogie or two pinions, a flexible pinion or
            wheelsets, a controlled drive or emergency brake, a plan with curves).
        """
        if not self.enabled:
            return
        if self.ramp_length_m >= self.piece_length_m:
            raise ScenarioError(f"expected the ramp ({self.ramp_length_m:g} m) to be shorter than the piece "
                                f"({self.piece_length_m:g} m)", origin, "rack_entry.ramp_length_m")
        n_ws = 4
        ws = list(self.adhesion_wheelsets)
        if not ws or len(set(ws)) != len(ws) or any(int(w) != w or not 1 <= w <= n_ws for w in ws):
            raise ScenarioError(f"expected distinct wheelset numbers 1-{n_ws}, got {ws}", origin, "rack_entry.adhesion_wheelsets")
        unsupported = (
            (scenario.solver.coupling != "staggered", "solver.coupling", "the linearised contact springs have no entry model; "
             "use 'staggered'"),
            (scenario.vehicle.pinion_mount != "wheelset", "vehicle.pinion_mount", "the entry drives the pinion through its drive "
             "line: it needs 'wheelset'"),
            (scenario.vehicle.pinion_count != 1, "vehicle.pinion_count", "the entry is modelled for one pinion"),
            (scenario.flex.pinion != "rigid", "flex.pinion", "the entry is modelled for a rigid pinion"),
            (scenario.flex.wheelsets != "rigid", "flex.wheelsets", "the adhesion drive's axle torques are applied to rigid "
             "wheelsets"),
            (scenario.drive.mode != "prescribed_speed", "drive.mode", "the entry prescribes the motor speed ('prescribed_speed')"),
            (math.isfinite(scenario.drive.emergency_brake_start_s) or math.isfinite(scenario.drive.emergency_brake_start_distance_m),
             "drive.emergency_brake_start_s", "no emergency brake with the entry"),
            (_curved_plan(scenario, origin), "track.alignment_file" if scenario.track.alignment_file else "track.alignment",
             "the entry is modelled on straight track (gradients and vertical curves allowed)"),
        )
        for bad, key, why in unsupported:
            if bad:
                raise ScenarioError(f"rack_entry.enabled = true: {why}", origin, key)
        from rackfem.gear.rack_entry import drop_distance_m

        drop = drop_distance_m(scenario, self.phase_offset, self.speed_mismatch)
        room = self.piece_length_m - 0.5
        if not drop <= room:
            raise ScenarioError(f"the arriving tooth at phase {self.phase_offset:g} reaches a gap only {drop:.2f} m after the "
                                f"piece's start at a speed mismatch of {self.speed_mismatch:g}; the piece ({self.piece_length_m:g} m) "
                                f"must leave 0.5 m after it: raise rack_entry.speed_mismatch or the piece length", origin,
                                "rack_entry.speed_mismatch")



def _curved_plan(scenario: "Scenario", origin: str | None) -> bool:
    """Whether the scenario's plan (``track.alignment`` or ``track.alignment_file``) has a curve, a transition or cant."""
    from rackfem.track.alignment import alignment_from_scenario

    return any(p.curvature_start_per_m or p.curvature_end_per_m or p.cant_start_m or p.cant_end_m
               for p in alignment_from_scenario(scenario, origin).plan)


SECTIONS: dict[str, type] = {
    "track": TrackParameters,
    "vehicle": VehicleParameters,
    "rack": RackParameters,
    "contact": ContactParameters,
    "solver": SolverParameters,
    "flex": FlexParameters,
    "study": StudyParameters,
    "sweep": SweepParameters,
    "irregularity": IrregularityParameters,
    "safety": SafetyParameters,
    "drive": DriveParameters,
    "rack_entry": RackEntryParameters,
}


@dataclass(frozen=True)
class Scenario:
    """A resolved scenario: one parameter set per section, plus provenance.

    Attributes
    ----------
    name
        Scenario name.
    sources
        Dotted key -> source of the value (the default's source or the file that set it).
    file
        The TOML file the scenario came from, if any.
    """

    name: str = "Ziyang rack test line (default)"
    description: str = "Reference paper, Machines 13(6):482 (2025), with the errata assumptions"
    track: TrackParameters = field(default_factory=TrackParameters)
    vehicle: VehicleParameters = field(default_factory=VehicleParameters)
    rack: RackParameters = field(default_factory=RackParameters)
    contact: ContactParameters = field(default_factory=ContactParameters)
    solver: SolverParameters = field(default_factory=SolverParameters)
    flex: FlexParameters = field(default_factory=FlexParameters)
    study: StudyParameters = field(default_factory=StudyParameters)
    sweep: SweepParameters = field(default_factory=SweepParameters)
    irregularity: IrregularityParameters = field(default_factory=IrregularityParameters)
    safety: SafetyParameters = field(default_factory=SafetyParameters)
    drive: DriveParameters = field(default_factory=DriveParameters)
    rack_entry: RackEntryParameters = field(default_factory=RackEntryParameters)
    sources: dict = field(default_factory=dict, compare=False)
    file: str | None = field(default=None, compare=False)

    def items(self):
        """Yield ``(section, key, value, unit, source)`` for every parameter."""
        for section in SECTIONS:
            obj = getattr(self, section)
            for f in fields(obj):
                dotted = f"{section}.{f.name}"
                yield section, f.name, getattr(obj, f.name), f.metadata["unit"], self.sources.get(dotted, f.metadata["source"])
