"""A family of fair scenarios: ranges of a scenario's values, and reproducible draws from them.

The paper fixes no stage length, flash period, brightness, distance or timing, so a result of Table 1
is a property only if it holds over every fair choice of them. A :class:`Family` is that set of
choices, read from a scenario's ``[family]`` table; a :class:`Draw` is one member: a value for every
varied parameter, which :meth:`Draw.overrides` writes into the scenario with the keys ``--set`` uses
(so a draw is an ordinary scenario, and runs as one).

**The parameters.** Each entry of ``[family.world]``, ``[family.timing]`` and ``[family.kinds.K]`` is
a range ``[low, high]`` for the scenario value of the same key (``world.noise_lsb``, ``timing.stage``,
``kinds.slow.period``...), drawn uniformly. Beside them:

* ``bearing_offset_deg = [low, high]``: every light switched on gets its own offset, added to its
  ``relative_deg`` (so it lies that far off its sensor's axis);
* ``mirror = p``: with probability ``p`` the draw is the left/right mirror image (every
  ``relative_deg`` ``r`` becomes ``-r``, before the offset);
* ``flash_phase = [low, high]``: how far into its cycle (a fraction) each flashing kind is when it is
  switched on, so that flash edges fall at any phase of the sampling grid (the lead-in and the stage
  length are drawn from continuous ranges too, so the events' edges fall off the grid at a uniform
  phase as well);
* ``faster = [["kinds.fast.period", "kinds.slow.period", 0.6]]``: pairs with a ratio that the first
  may not exceed over the second; a pair that breaks it is drawn again (both values), so the pair is
  uniform over the region the rule allows.

Every parameter is drawn independently of the others (apart from the pairs of ``faster``).

**Seeding.** Draw ``k`` of family seed ``s`` is a pure function of ``(s, k)``: parameter number ``i``
(in the sorted order of the parameters' names) takes the uniform number ``(k, i)`` of the family
stream of seed ``s`` (:mod:`sims.random`), a redrawn pair ``(k, i + 1000 j)`` at its ``j``-th retry.
So a draw does not depend on how many draws are made, or which come before it.

Example:
    >>> family = Family.from_table({"world": {"noise_lsb": [0.5, 2.0]}, "mirror": 0.5})
    >>> first = family.draw(0)
    >>> sorted(first.values), 0.5 <= first.values["world.noise_lsb"] <= 2.0
    (['mirror', 'world.noise_lsb'], True)
    >>> first == family.draw(0), first == family.draw(1)
    (True, False)
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import torch

from sims import random

__all__ = ["Draw", "Family"]

#: the top-level tables of ``[family]`` whose entries are ranges of the scenario value of the same key
_TABLES = ("world", "timing", "kinds")
#: how many times a pair that breaks its ``faster`` rule is redrawn before the family is refused
_RETRIES = 200


def _range(key: str, value: Any) -> tuple[float, float]:
    if (
        not isinstance(value, Sequence)
        or isinstance(value, str)
        or len(value) != 2
        or not all(isinstance(v, int | float) and not isinstance(v, bool) for v in value)
        or not all(math.isfinite(v) for v in value)
        or value[0] > value[1]
    ):
        raise ValueError(f"family {key}: expected a range [low, high] of two finite numbers, got {value!r}")
    return (float(value[0]), float(value[1]))


def _flatten(prefix: str, table: Mapping[str, Any], into: dict[str, tuple[float, float]]) -> None:
    for name, value in table.items():
        key = f"{prefix}.{name}"
        if isinstance(value, Mapping):
            _flatten(key, value, into)
        else:
            into[key] = _range(key, value)


@dataclass(frozen=True)
class Draw:
    """One member of a :class:`Family`: ``values`` by parameter name, and which draw it is.

    Attributes:
        index: the draw number ``k``.
        seed: the family seed ``s``.
        values: parameter name -> drawn value: the scenario keys (``"world.noise_lsb"``...),
            ``"mirror"`` (1.0 or 0.0), ``"bearing_offset_deg.E.S"`` (experiment ``E``'s stage ``S``,
            1-based) and ``"flash_phase.K"`` (kind ``K``).
    """

    index: int
    seed: int
    values: Mapping[str, float] = field(default_factory=dict)

    def overrides(self, scenario: Mapping[str, Any]) -> list[str]:
        """``key=value`` overrides (the keys ``--set`` takes) that make ``scenario`` (its data) this draw.

        The offsets and the mirror image change each stage's ``relative_deg`` (a number, or a table by
        placement); a flashing kind's phase is written in seconds of its drawn period.
        """
        result = [
            f"{key}={value!r}" for key, value in sorted(self.values.items()) if key.split(".")[0] in _TABLES
        ]
        mirrored = self.values.get("mirror", 0.0) > 0.5
        for e, experiment in enumerate(scenario.get("experiment", [])):
            for s, stage in enumerate(experiment.get("stages", [])):
                if "relative_deg" not in stage:
                    continue
                offset = self.values.get(f"bearing_offset_deg.{experiment['number']}.{s + 1}", 0.0)
                relative = stage["relative_deg"]
                places = relative.items() if isinstance(relative, Mapping) else [(None, relative)]
                for place, degrees in places:
                    turned = (-float(degrees) if mirrored else float(degrees)) % 360.0 + offset
                    key = f"experiment.{e}.stages.{s}.relative_deg" + (f".{place}" if place else "")
                    result.append(f"{key}={turned!r}")
        kinds = scenario.get("kinds", {})
        for name, kind in sorted(kinds.items()):
            fraction = self.values.get(f"flash_phase.{name}")
            if fraction is None or kind.get("kind") != "flashing":
                continue
            period = self.values.get(f"kinds.{name}.period", float(kind.get("period", 0.4)))
            result.append(f"kinds.{name}.phase={fraction * period!r}")
        return result


@dataclass(frozen=True)
class Family:
    """Ranges of a scenario's values (see the module docstring); :meth:`draw` makes members.

    Attributes:
        ranges: parameter name -> ``(low, high)``: the scenario keys, and the per-light
            ``bearing_offset_deg`` and per-kind ``flash_phase`` as given (expanded per light and kind
            by :meth:`draw`).
        mirror: probability of the mirror image.
        faster: ``(first, second, ratio)``: ``first <= ratio * second`` in every draw.
        lights: ``(experiment, stage)`` of every stage that switches a light on (1-based), for the
            bearing offsets; ``kinds``: the flashing kinds, for the phases.
    """

    ranges: Mapping[str, tuple[float, float]]
    mirror: float = 0.0
    faster: tuple[tuple[str, str, float], ...] = ()
    lights: tuple[tuple[int, int], ...] = ()
    kinds: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        if not 0.0 <= self.mirror <= 1.0:
            raise ValueError(f"family mirror: expected a probability in [0, 1], got {self.mirror!r}")
        for first, second, ratio in self.faster:
            for key in (first, second):
                if key not in self.ranges:
                    raise ValueError(
                        f"family faster: {key!r} is not a varied value; varied: {sorted(self.ranges)}"
                    )
            low_first, low_second = self.ranges[first][0], self.ranges[second][1]
            if not (ratio > 0 and low_first <= ratio * low_second):
                raise ValueError(
                    f"family faster: no draw can have {first} <= {ratio} x {second} within their ranges"
                )

    @classmethod
    def from_table(cls, table: Mapping[str, Any], scenario: Mapping[str, Any] | None = None) -> Family:
        """The family of a ``[family]`` table; ``scenario`` (the rest of the file's data) names the lights
        that get a bearing offset and the flashing kinds that get a phase."""
        known = {*_TABLES, "bearing_offset_deg", "mirror", "flash_phase", "faster"}
        unknown = sorted(set(table) - known)
        if unknown:
            raise ValueError(f"family: unknown keys {unknown}; valid keys: {', '.join(sorted(known))}")
        ranges: dict[str, tuple[float, float]] = {}
        for name in _TABLES:
            if name in table:
                if not isinstance(table[name], Mapping):
                    raise ValueError(f"family {name}: expected a table of ranges, got {table[name]!r}")
                _flatten(name, table[name], ranges)
        for name in ("bearing_offset_deg", "flash_phase"):
            if name in table:
                ranges[name] = _range(name, table[name])
        mirror = table.get("mirror", 0.0)
        if isinstance(mirror, bool) or not isinstance(mirror, int | float):
            raise TypeError(f"family mirror: expected a probability in [0, 1], got {mirror!r}")
        faster = []
        for rule in table.get("faster", []):
            if not (isinstance(rule, Sequence) and len(rule) == 3 and isinstance(rule[2], int | float)):
                raise ValueError(f"family faster: expected [first key, second key, ratio], got {rule!r}")
            faster.append((str(rule[0]), str(rule[1]), float(rule[2])))
        data = scenario or {}
        lights = tuple(
            (int(experiment["number"]), s + 1)
            for experiment in data.get("experiment", [])
            for s, stage in enumerate(experiment.get("stages", []))
            if "relative_deg" in stage
        )
        kinds = tuple(sorted(k for k, v in data.get("kinds", {}).items() if v.get("kind") == "flashing"))
        return cls(ranges, float(mirror), tuple(faster), lights, kinds)

    def parameters(self) -> list[tuple[str, tuple[float, float]]]:
        """Every drawn parameter and its range, in the order that numbers their random draws."""
        expanded: dict[str, tuple[float, float]] = {}
        for key, bounds in self.ranges.items():
            if key == "bearing_offset_deg":
                expanded.update({f"{key}.{e}.{s}": bounds for e, s in self.lights})
            elif key == "flash_phase":
                expanded.update({f"{key}.{k}": bounds for k in self.kinds})
            else:
                expanded[key] = bounds
        if self.mirror > 0:
            expanded["mirror"] = (0.0, 1.0)
        return sorted(expanded.items())

    def draw(self, index: int, seed: int = 0) -> Draw:
        """Draw number ``index`` of family seed ``seed`` (see the module docstring)."""
        if index < 0:
            raise ValueError(f"draw index must be >= 0, got {index}")
        parameters = self.parameters()
        slot = {name: i for i, (name, _) in enumerate(parameters)}
        key = random.stream_key(torch.tensor([seed], dtype=torch.int64), random.FAMILY)
        counter = torch.tensor([index], dtype=torch.int64)

        def uniform(indices: list[int]) -> list[float]:
            return random.uniform(key, counter, torch.tensor(indices, dtype=torch.int64))[0].tolist()

        u = dict(zip([name for name, _ in parameters], uniform(list(range(len(parameters)))), strict=True))
        for first, second, ratio in self.faster:
            for retry in range(1, _RETRIES + 1):
                if self._value(first, u[first]) <= ratio * self._value(second, u[second]):
                    break
                u[first], u[second] = uniform([slot[first] + 1000 * retry, slot[second] + 1000 * retry])
            else:
                raise ValueError(
                    f"family faster: no draw with {first} <= {ratio} x {second} in {_RETRIES} tries"
                )
        values = {}
        for name, _ in parameters:
            values[name] = float(u[name] < self.mirror) if name == "mirror" else self._value(name, u[name])
        return Draw(index, seed, values)

    def _value(self, name: str, u: float) -> float:
        base = name.split(".")[0] if name.split(".")[0] in ("bearing_offset_deg", "flash_phase") else name
        low, high = self.ranges[base]
        return low + (high - low) * u
