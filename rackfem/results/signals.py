"""The registry of recorded signals: name, unit and description of every signal of a run.

The registry is generated from the vehicle's :class:`~rackfem.vehicle.topology.VehicleTopology`,
so a vehicle with other counts of wheels, suspensions or pinions gets its signals named by the
same rule; the recorder (:class:`rackfem.simulation.recorder.Recorder`) fills them in registry
order, and the result file stores each with its unit (docs/interface.md).

Naming rule
-----------
* numbered parts count from 1 in the topology's numbering (docs/interface.md): ``wheel_{k}_...``
  for every wheel, ``wheelset_{i}_...`` for every wheelset, ``secondary_{i}_...`` for every
  secondary suspension;
* pinions: pinion 1 keeps the unnumbered names ``pinion_<quantity>`` (``pinion_mesh_force``,
  ``pinion_acc_x``, ...); pinion k >= 2 is ``pinion_{k}_<quantity>`` (``pinion_2_mesh_force``);
* the order is the one of the rack car's signals (``time`` first, ``carbody_pitch_rate`` and then
  ``pinion_lift`` last of them), the signals of pinions 2, 3, ... follow at the end, so the default train's list and
  order are unchanged.

For the default topology the names and units are exactly those of the result file contract;
:data:`SIGNAL_UNITS` holds the signals every result file has (its first table rows).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

#: per-pinion quantities: (quantity, unit, description); pinion k's signal is :func:`pinion_signal_name`
PINION_QUANTITIES: tuple[tuple[str, str, str], ...] = (
    ("mesh_force", "N", "total normal tooth force pinion-rack"),
    ("acc_x", "m/s^2", "pinion centre acceleration along the track"),
    ("acc_z", "m/s^2", "pinion centre acceleration normal to the track plane"),
    ("mesh_force_x", "N", "mesh force on the pinion along the track"),
    ("mesh_force_z", "N", "mesh force on the pinion normal to the track plane"),
    ("mesh_stiffness", "N/m", "current mesh stiffness"),
    ("mesh_state", "-", "contact state: 1 driving flank, 0 separated, -1 back flank only"),
    ("lift", "m", "pinion centre height above its nominal engaged position relative to the rack under it "
                  "(centre-distance change; engagement depth = working depth - lift)"),
)


@dataclass(frozen=True)
class Signal:
    """One recorded signal.

    Attributes
    ----------
    name
        Dataset name in the result file.
    unit
        Unit string (``"-"`` dimensionless).
    description
        What it is (docs/interface.md).
    quantity
        The recorder's quantity it is a column of (e.g. ``wheel_normal_force``).
    index
        Column of that quantity (0-based: wheel, wheelset, secondary, pinion or axis).
    sampled
        Picked rather than low-pass filtered on decimation (the time axis, a discrete state).
    contract
        One of the signals every result file has (:data:`SIGNAL_UNITS`).
    """

    name: str
    unit: str
    description: str
    quantity: str
    index: int = 0
    sampled: bool = False
    contract: bool = False


def pinion_signal_name(number: int, quantity: str) -> str:
    """``pinion_<quantity>`` for pinion 1, ``pinion_{number}_<quantity>`` for the others."""
    return f"pinion_{quantity}" if number == 1 else f"pinion_{number}_{quantity}"


class SignalRegistry:
    """The ordered signals of one vehicle topology (iterable, ``len``, ``in`` and ``[name]``)."""

    def __init__(self, signals: tuple[Signal, ...]):
        self.signals = tuple(signals)
        self._by_name = {s.name: s for s in self.signals}
        if len(self._by_name) != len(self.signals):
            raise ValueError("duplicate signal names in the registry")

    def __iter__(self):
        return iter(self.signals)

    def __len__(self) -> int:
        return len(self.signals)

    def __contains__(self, name: str) -> bool:
        return name in self._by_name

    def __getitem__(self, name: str) -> Signal:
        return self._by_name[name]

    @property
    def names(self) -> tuple[str, ...]:
        """Signal names in recording order."""
        return tuple(s.name for s in self.signals)

    @property
    def units(self) -> dict[str, str]:
        """Name -> unit."""
        return {s.name: s.unit for s in self.signals}

    @property
    def sampled(self) -> tuple[str, ...]:
        """Names picked, not filtered, on decimation."""
        return tuple(s.name for s in self.signals if s.sampled)

    def index(self, name: str) -> int:
        """Column of ``name`` in the recorded table."""
        return self.names.index(name)


def signal_registry(topology=None) -> SignalRegistry:
    """The signals of ``topology`` (default: :meth:`VehicleTopology.default`, the rack car).

    See the module docstring for the naming rule.
    """
    if topology is None:
        return _default_registry()
    return _build(topology)


@lru_cache(maxsize=1)
def _default_registry() -> SignalRegistry:
    from rackfem.vehicle.topology import VehicleTopology

    return _build(VehicleTopology.default())


def _build(topology) -> SignalRegistry:
    n_sec = len(topology.links_of("secondary"))
    wheels = [w.number for w in topology.wheels]
    wheelsets = [b.number for b in topology.of_kind("wheelset")]
    pinions = [p.number for p in topology.pinions]
    pq = {q: (u, d) for q, u, d in PINION_QUANTITIES}
    out: list[Signal] = [Signal("time", "s", "time from the start of the running stage", "time", sampled=True, contract=True)]
    out += [Signal(f"carbody_acc_{a}", "m/s^2", f"car-body centre of mass acceleration along {a}", "carbody_acc", i, contract=True)
            for i, a in enumerate("xyz")]
    out += [Signal(f"secondary_{i + 1}_acc_z", "m/s^2", f"vertical acceleration of the bogie-side point of secondary suspension {i + 1}",
                   "secondary_acc_z", i, contract=True) for i in range(n_sec)]
    for part, what in (("normal", "normal to the track plane"), ("lateral", "lateral")):
        out += [Signal(f"wheel_{k}_{part}_force", "N", f"force {what} on wheel {k} (tread plus flange)", f"wheel_{part}_force", i,
                       contract=True) for i, k in enumerate(wheels)]

    def pinion(number: int, index: int, quantity: str, contract: bool = False) -> Signal:
        unit, desc = pq[quantity]
        return Signal(pinion_signal_name(number, quantity), unit, f"pinion {number}: {desc}", f"pinion_{quantity}", index,
                      sampled=quantity == "mesh_state", contract=contract)

    out += [pinion(1, 0, q, contract=True) for q in ("mesh_force", "acc_x", "acc_z")]
    out.append(Signal("train_speed", "m/s", "car-body speed along the track", "train_speed", contract=True))
    out += [pinion(1, 0, q) for q in ("mesh_force_x", "mesh_force_z", "mesh_stiffness", "mesh_state")]
    out += [Signal(f"wheel_{k}_longitudinal_force", "N", f"longitudinal force on wheel {k} (tread plus flange)",
                   "wheel_longitudinal_force", i) for i, k in enumerate(wheels)]
    out += [Signal(f"secondary_{i + 1}_deflection_z", "m", f"vertical deflection of secondary suspension {i + 1}",
                   "secondary_deflection_z", i) for i in range(n_sec)]
    out += [Signal(f"wheelset_{n}_spin", "rad/s", f"spin rate of wheelset {n} about its axle", "wheelset_spin", i)
            for i, n in enumerate(wheelsets)]
    out += [Signal(f"secondary_{i + 1}_force_z", "N", f"vertical force of secondary suspension {i + 1} on the car body",
                   "secondary_force_z", i) for i in range(n_sec)]
    out += [Signal(f"wheelset_{n}_lateral_displacement", "m", f"lateral displacement of wheelset {n}",
                   "wheelset_lateral_displacement", i) for i, n in enumerate(wheelsets)]
    out += [Signal(f"wheelset_{n}_yaw", "rad", f"yaw angle of wheelset {n}", "wheelset_yaw", i) for i, n in enumerate(wheelsets)]
    out.append(Signal("carbody_pitch_rate", "rad/s", "car-body pitch rate", "carbody_pitch_rate"))
    out.append(Signal("travelled_distance", "m", "car-body travel along the track since the start of the record", "travelled_distance"))
    out.append(Signal("drive_torque", "N m", "torque of the drive on the pinion's drive line (motor side, pinion 1)", "drive_torque"))
    out.append(pinion(1, 0, "lift"))  # after the rack car's older signals: their order is unchanged
    for index, number in enumerate(pinions[1:], start=1):
        out += [pinion(number, index, q) for q, _, _ in PINION_QUANTITIES]
    return SignalRegistry(tuple(out))


#: Name -> unit of the signals every result file has (the rack car's contract signals, docs/interface.md).
SIGNAL_UNITS: dict[str, str] = {s.name: s.unit for s in _default_registry() if s.contract}


#: The signals of the rack entry (``rack_entry.enabled``, :mod:`rackfem.simulation.rack_entry`), after all others;
#: ``index`` is the column of :attr:`rackfem.simulation.rack_entry.RackEntry.QUANTITIES`.
RACK_ENTRY_SIGNALS: tuple[Signal, ...] = (
    Signal("rack_entry_piece_deflection", "m", "downward deflection of the entry piece (its stop at 0)", "rack_entry", 0),
    Signal("rack_entry_top_force", "N", "normal force of the pinion tip on a rack tooth top land", "rack_entry", 1),
    Signal("rack_entry_push_down_force", "N", "downward force of the pinion on the entry piece (tooth top and flanks; 0 off the piece)",
           "rack_entry", 2),
    Signal("rack_entry_region", "-", "pinion at the entry: 0 before it, 1 a tooth in a gap, 2 the tip on a tooth top", "rack_entry", 3,
           sampled=True),
    Signal("rack_entry_adhesion_torque", "N m", "total axle torque of the adhesion drive", "rack_entry", 4),
    Signal("rack_entry_engagement_depth", "m", "engagement depth at the entry (pinion tip below the rack tooth tops)", "rack_entry", 5),
)
