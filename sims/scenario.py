"""Scenario files: the paper's experiments as data (TOML), with command-line overrides.

A Table 1 scenario (``sims/scenarios/table1.toml``) has four tables:

* ``[world]``: the simulated robot and its sensors (sample period, jitter, noise in 8-bit steps,
  ambient, lobe, fall-off, wheel noise, geometry) and the lights' ``distance`` and ``intensity``.
* ``[timing]``: ``lead_in`` (seconds of darkness before stage 1, not a stage), ``stage`` (seconds
  between events), ``window`` (seconds after an event in which the response is scored) and
  ``tolerance_deg`` (how close to a light a turn must end to face it).
* ``[kinds]``: named light kinds, each a table of :class:`sims.lights.LightSpec` fields
  (``kind``, ``period``, ``duty``, ``pattern``...).
* ``[[experiment]]``: ``number`` and ``stages``, a list of events. A stage switches the light
  ``light`` on (``kind``, ``relative_deg``; the light keeps shining afterwards) or, with
  ``switch = "off"``, switches an earlier light off. A light switched on is placed, just before its
  event, ``world.distance`` metres from the robot at ``relative_deg`` degrees from the robot's true
  heading (so on a chosen sensor, whatever the robot did before). ``expected`` is ``"turn"`` or
  ``"none"``, or a table keyed by forgetting (``on``/``off``) or by placement
  (``different``/``same``); a ``relative_deg`` given as a table keyed by placement makes the
  experiment run once per placement.

Stage ``k`` (1-based) has its event at ``lead_in + (k - 1) * stage`` seconds.

Overrides are ``key=value`` strings with a dotted key into the file (``world.noise_lsb=2``,
``timing.stage=12``, ``experiment.1.stages.2.bearing_deg.same=300``; list items by 0-based index)
and a TOML value (strings may be bare). A key that does not exist is an error naming the valid ones.

Example:
    >>> scenario = load_scenario(overrides=["world.noise_lsb=2"])
    >>> scenario.world["noise_lsb"]
    2
    >>> [(v.experiment, v.placement, len(v.stages)) for v in scenario.variants()]
    [(1, None, 4), (2, 'different', 3), (2, 'same', 3), (3, 'different', 3), (3, 'same', 3)]
"""

from __future__ import annotations

import copy
import math
import tomllib
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import torch

from sims.drive import DifferentialDrive
from sims.lights import LightSpec
from sims.sensors import LightSensors
from sims.world import LightWorld

__all__ = [
    "PLACEMENTS",
    "SCENARIOS",
    "Scenario",
    "Stage",
    "Variant",
    "apply_overrides",
    "load_scenario",
    "parse_value",
    "scenario_path",
]

#: The folder of the scenario files shipped with the project.
SCENARIOS = Path(__file__).resolve().parent / "scenarios"
#: Placements of a stage-3 copy: on a sensor that has never seen its kind, or on one that has.
PLACEMENTS = ("different", "same")
_OUTCOMES = ("turn", "none")


def scenario_path(name: str) -> Path:
    """The shipped scenario file ``name`` (``"table1"`` or ``"patterns"``)."""
    path = SCENARIOS / f"{name}.toml"
    if not path.exists():
        shipped = sorted(p.stem for p in SCENARIOS.glob("*.toml"))
        raise ValueError(f"no scenario {name!r}; shipped scenarios: {', '.join(shipped)}")
    return path


def parse_value(text: str) -> Any:
    """A TOML value (``2``, ``0.5``, ``true``, ``[1, 2]``, ``"x"``), or the text itself (a bare string).

    >>> parse_value("0.5"), parse_value("false"), parse_value("som")
    (0.5, False, 'som')
    """
    try:
        return tomllib.loads(f"v = {text}")["v"]
    except tomllib.TOMLDecodeError:
        return text


def apply_overrides(data: dict[str, Any], overrides: Sequence[str]) -> dict[str, Any]:
    """A copy of ``data`` with each ``key=value`` override applied (see the module docstring).

    >>> apply_overrides({"world": {"noise_lsb": 1.0}}, ["world.noise_lsb=0.5"])
    {'world': {'noise_lsb': 0.5}}
    >>> apply_overrides({"world": {"noise_lsb": 1.0}}, ["world.noise=0.5"])
    Traceback (most recent call last):
    ...
    ValueError: override 'world.noise=0.5': no key 'noise' in world; valid keys: noise_lsb
    """
    result = copy.deepcopy(data)
    for override in overrides:
        key, sep, text = override.partition("=")
        if not sep or not key.strip():
            raise ValueError(f"override {override!r}: expected key=value, e.g. world.noise_lsb=2")
        parts = key.strip().split(".")
        node: Any = result
        for depth, part in enumerate(parts):
            where = ".".join(parts[:depth]) or "the scenario"
            last = depth == len(parts) - 1
            if isinstance(node, list):
                if not part.isdigit() or int(part) >= len(node):
                    raise ValueError(f"override {override!r}: {where} is a list of {len(node)}; use an index")
                index: Any = int(part)
            elif isinstance(node, dict):
                if part not in node:
                    raise ValueError(
                        f"override {override!r}: no key {part!r} in {where}; "
                        f"valid keys: {', '.join(sorted(node))}"
                    )
                index = part
            else:
                raise TypeError(f"override {override!r}: {where} is a value, not a table")
            if last:
                node[index] = parse_value(text.strip())
            else:
                node = node[index]
    return result


@dataclass(frozen=True)
class Stage:
    """One event of a run.

    Attributes:
        number: 1-based, numbered as in Table 1.
        name: as in Table 1 ("Constant On"...).
        light: index of the light switched on or off in the run's list of lights.
        switch: ``"on"`` or ``"off"``.
        time: seconds of simulated time of the event.
        expected: ``{"on": ..., "off": ...}``: the expected observation per forgetting setting.
    """

    number: int
    name: str
    light: int
    switch: str
    time: float
    expected: Mapping[str, str]


@dataclass(frozen=True)
class Variant:
    """One run of an experiment: its lights (with their schedules), its stages, and when it ends (s).

    ``placements`` holds, per light, ``(time, light, radians from the robot's heading)``: where to
    place it just before it is switched on.
    """

    experiment: int
    placement: str | None
    lights: tuple[LightSpec, ...]
    stages: tuple[Stage, ...]
    end: float
    placements: tuple[tuple[float, int, float], ...] = ()


def _pick(value: Any, key: str, what: str, valid: Sequence[str]) -> Any:
    if not isinstance(value, dict):
        return value
    if key not in value:
        raise ValueError(f"{what}: no entry for {key!r}; give one for each of {', '.join(valid)}")
    return value[key]


class Scenario:
    """A loaded scenario: the raw data (after overrides) and what is built from it."""

    def __init__(self, data: dict[str, Any], source: str) -> None:
        self.data = data
        self.source = source
        for table in ("world", "timing"):
            if not isinstance(data.get(table), dict):
                raise TypeError(f"scenario {source}: needs a [{table}] table")

    @property
    def world(self) -> dict[str, Any]:
        """The ``[world]`` table."""
        world: dict[str, Any] = self.data["world"]
        return world

    @property
    def timing(self) -> dict[str, Any]:
        """The ``[timing]`` table."""
        timing: dict[str, Any] = self.data["timing"]
        return timing

    @property
    def noise_lsb(self) -> float:
        """Sensor noise in 8-bit steps."""
        return float(self.world["noise_lsb"])

    def light(
        self, kind: str, bearing_deg: float, schedule: tuple[tuple[float, float], ...], name: str
    ) -> LightSpec:
        """A light of the named ``kind`` at world ``bearing_deg``, ``world.distance`` from the origin."""
        kinds = self.data.get("kinds", {})
        if kind not in kinds:
            raise ValueError(
                f"scenario {self.source}: unknown light kind {kind!r}; kinds: {', '.join(kinds)}"
            )
        return LightSpec.from_dict(
            {
                "intensity": float(self.world["intensity"]),
                **kinds[kind],
                "bearing_deg": float(bearing_deg),
                "distance": float(self.world["distance"]),
                "schedule": schedule,
                "name": name,
            }
        )

    def variants(self) -> list[Variant]:
        """Every run of every ``[[experiment]]``: one per placement where a stage has placements."""
        runs = []
        for experiment in self.data.get("experiment", []):
            stages = experiment["stages"]
            placed = any(isinstance(stage.get("relative_deg"), dict) for stage in stages)
            for placement in PLACEMENTS if placed else (None,):
                runs.append(self._variant(int(experiment["number"]), placement, stages))
        return runs

    def _variant(self, number: int, placement: str | None, stages: Sequence[Mapping[str, Any]]) -> Variant:
        lead_in, gap = float(self.timing["lead_in"]), float(self.timing["stage"])
        what = f"scenario {self.source}, experiment {number}"
        names: list[str] = []
        switched: dict[str, list[float]] = {}
        placed: dict[str, tuple[str, float]] = {}
        events = []
        for k, stage in enumerate(stages):
            time = lead_in + k * gap
            name, switch = str(stage["light"]), str(stage.get("switch", "on"))
            if switch == "on":
                if name in placed:
                    raise ValueError(f"{what}: light {name!r} is switched on twice")
                bearing = float(
                    _pick(stage["relative_deg"], placement or "", f"{what} stage {k + 1}", PLACEMENTS)
                )
                placed[name] = (str(stage["kind"]), bearing)
                names.append(name)
                switched[name] = [time, math.inf]
            elif switch == "off":
                if name not in switched or switched[name][1] != math.inf:
                    raise ValueError(f"{what}: light {name!r} is switched off before it is switched on")
                switched[name][1] = time
            else:
                raise ValueError(f"{what} stage {k + 1}: switch must be 'on' or 'off', got {switch!r}")
            expected = stage["expected"]
            if isinstance(expected, dict) and set(expected) <= set(PLACEMENTS):
                expected = _pick(expected, placement or "", f"{what} stage {k + 1} expected", PLACEMENTS)
            by_forgetting = {
                f: str(_pick(expected, f, f"{what} stage {k + 1}", ("on", "off"))) for f in ("on", "off")
            }
            if set(by_forgetting.values()) - set(_OUTCOMES):
                raise ValueError(f"{what} stage {k + 1}: expected must be one of {_OUTCOMES}, got {expected}")
            events.append(Stage(k + 1, str(stage["name"]), names.index(name), switch, time, by_forgetting))
        lights = tuple(
            self.light(placed[name][0], placed[name][1], ((switched[name][0], switched[name][1]),), name)
            for name in names
        )
        placements = tuple(
            (switched[name][0], names.index(name), math.radians(placed[name][1])) for name in names
        )
        return Variant(number, placement, lights, tuple(events), lead_in + len(stages) * gap, placements)

    def make_world(
        self,
        lights: Sequence[Sequence[LightSpec]],
        seeds: Sequence[int],
        *,
        device: torch.device | str | None = None,
    ) -> LightWorld:
        """The batched world: world ``b`` holds ``lights[b]`` and seed ``seeds[b]``."""
        w = self.world
        drive = DifferentialDrive(
            wheel_base=float(w["wheel_base"]),
            max_speed=float(w["max_speed"]),
            wheel_noise=float(w["wheel_noise"]),
        )
        sensors = LightSensors(
            lobe_exponent=float(w["lobe_exponent"]),
            falloff_distance=float(w["falloff_distance"]),
            ambient=float(w["ambient"]),
            noise_lsb=float(w["noise_lsb"]),
        )
        return LightWorld(
            lights,
            seeds=list(seeds),
            drive=drive,
            sensors=sensors,
            sample_period=float(w["sample_period"]),
            sample_jitter=float(w["sample_jitter"]),
            device=device,
        )


def load_scenario(
    path: str | Path | None = None, overrides: Sequence[str] = (), *, name: str = "table1"
) -> Scenario:
    """Read a scenario file (default: the shipped ``name``) and apply ``overrides``."""
    file = Path(path) if path is not None else scenario_path(name)
    try:
        with file.open("rb") as handle:
            data = tomllib.load(handle)
    except FileNotFoundError as error:
        raise ValueError(f"scenario file {str(file)!r} not found") from error
    except tomllib.TOMLDecodeError as error:
        raise ValueError(f"scenario file {str(file)!r} is not valid TOML: {error}") from error
    return Scenario(apply_overrides(data, overrides), str(file))
