"""Scenario files: the paper's experiments as data (TOML), checked, with command-line overrides.

A Table 1 scenario (``sims/scenarios/table1.toml``, the format :data:`FORMATS` calls ``table1``) has four
tables:

* ``[world]``: the simulated robot and its sensors (sample period, jitter, noise in 8-bit steps,
  ambient, lobe, fall-off, wheel noise, geometry) and the lights' ``distance`` and ``intensity``.
* ``[timing]``: ``lead_in`` (seconds of darkness before stage 1, not a stage), ``stage`` (seconds
  between events), ``window`` (seconds after an event in which the response is scored),
  ``tolerance_deg`` (how close to a light a turn must end to face it) and ``scan_stage`` (seconds per
  stage in the scan experiment).
* ``[kinds]``: named light kinds, each a table of :class:`sims.lights.LightSpec` fields
  (``kind``, ``period``, ``duty``, ``pattern``, ``phase``, ``intensity``).
* ``[[experiment]]``: ``number`` and ``stages``, a list of events. A stage switches the light
  ``light`` on (``kind``, ``relative_deg``; the light keeps shining afterwards) or, with
  ``switch = "off"``, switches an earlier light off. A light switched on is placed, just before its
  event, ``world.distance`` metres from the robot at ``relative_deg`` degrees from the robot's true
  heading (so on a chosen sensor, whatever the robot did before). ``expected`` is ``"turn"`` or
  ``"none"``, or a table keyed by forgetting (``on``/``off``) or by placement
  (``different``/``same``); a ``relative_deg`` given as a table keyed by placement makes the
  experiment run once per placement.

Stage ``k`` (1-based) has its event at ``lead_in + (k - 1) * stage`` seconds.

The pattern scenario (``sims/scenarios/patterns.toml``, format ``patterns``) has ``[world]``, a
``[timing]`` of ``lead_in``, ``segment``, ``window``, ``jitter`` (a list) and ``forgetting``, and
``[patterns]`` (see :mod:`sims.experiments.patterns`).

Every file is checked against its format by the settings' validator (:func:`sims.settings.check`):
unknown tables and keys are refused with the valid names, missing ones named, types and ranges
checked by meaning (times of a run from 0 to an hour, distances up to a kilometre, a sample period from
1 ms to 10 s, noise within an 8-bit count, fractions within ``[0, 1]``, a stage list not empty, each
bound with its reason in the message), and
the stages' meaning (a light switched off before it is switched on...); every error names the key
(``timing.stage``, ``experiment.0.stages.1.kind``) and the file, or the ``--set`` that gave the value.

Overrides (``--set``) are :class:`~sims.settings.Assignment` s with a dotted key into the file
(``world.noise_lsb=2``, ``timing.stage=12``, ``experiment.1.stages.2.relative_deg.same=300``; list
items by 0-based index) and a TOML value (strings may be bare); a key that is not in the file is an
error naming the valid ones.

The emulator holds its lights still (:func:`fixed_lights`): ``layout = "start"`` places each at its
``relative_deg`` from the robot's starting heading, ``"chain"`` each one ``relative_deg`` further round
from the light switched on before it.

Example:
    >>> scenario = load_scenario(overrides=["world.noise_lsb=2"])
    >>> scenario.world["noise_lsb"]
    2.0
    >>> [(v.experiment, v.placement, len(v.stages)) for v in scenario.variants()]
    [(1, None, 4), (2, 'different', 3), (2, 'same', 3), (3, 'different', 3), (3, 'same', 3)]
    >>> load_scenario(overrides=["timing.stage=-1"])
    Traceback (most recent call last):
    ...
    sims.settings.SettingsError: --set: timing.stage: expected a number (float) in (0, 3600], got -1 (seconds of a run: more than an hour is no experiment's)
"""

from __future__ import annotations

import copy
import math
import typing
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Annotated, Any, Literal, TypedDict

import torch

from neotorch.angles import wrap_angle
from sims.drive import DifferentialDrive
from sims.lights import LightSpec
from sims.sensors import LightSensors
from sims.settings import (
    Assignment,
    NonEmpty,
    Range,
    SettingsError,
    assignment,
    check_table,
    read_file,
    read_toml,
)
from sims.world import LightWorld

__all__ = [
    "FORMATS",
    "LAYOUTS",
    "PLACEMENTS",
    "SCENARIOS",
    "Scenario",
    "Stage",
    "Variant",
    "apply_overrides",
    "fixed_lights",
    "load_scenario",
    "make_world",
    "scenario_path",
    "tables",
]

#: The folder of the scenario files shipped with the project.
SCENARIOS = Path(__file__).resolve().parent / "scenarios"
#: Placements of a stage-3 copy: on a sensor that has never seen its kind, or on one that has.
PLACEMENTS = ("different", "same")
#: How :func:`fixed_lights` places a run's lights in a world that does not move them.
LAYOUTS = ("start", "chain")

_FRACTION = Range(0, 1)
#: bounds by meaning: what keeps a run finite and its arithmetic within floats (messages give the reason)
_HOUR = "seconds of a run: more than an hour is no experiment's"
_DURATION = Range(0, 3600, low_open=True, why=_HOUR)
_TIME = Range(0, 3600, why=_HOUR)
_DISTANCE = Range(0, 1000, low_open=True, why="metres: farther than a kilometre is no light to a robot's sensor")
_SAMPLE_PERIOD = Range(
    0.001, 10, why="seconds: the simulator steps once a sample, so below 1 ms a run is millions of steps"
)


class World(TypedDict):
    """``[world]``: the simulated robot, its sensors and the lights' distance and brightness (see the files)."""

    sample_period: Annotated[float, _SAMPLE_PERIOD]
    sample_jitter: Annotated[float, Range(0, 10, why="seconds of jitter in a sample period of at most 10")]
    noise_lsb: Annotated[float, Range(0, 255, why="8-bit steps: an A/D count spans 255")]
    ambient: Annotated[float, _FRACTION]
    lobe_exponent: Annotated[float, Range(0, 100, low_open=True, why="cos(phi)^100 is a lobe of 7 degrees")]
    falloff_distance: Annotated[float, _DISTANCE]
    wheel_noise: Annotated[float, Range(0, 1, high_open=True, why="a fraction of the wheel's speed")]
    wheel_base: Annotated[float, Range(0, 10, low_open=True, why="metres between the wheels")]
    max_speed: Annotated[float, Range(0, 100, low_open=True, why="metres a second")]
    distance: Annotated[float, _DISTANCE]
    intensity: Annotated[float, Range(0, 100, why="fractions of full scale at a metre: 100 saturates any sensor")]


class Table1Timing(TypedDict):
    """``[timing]`` of a Table 1 scenario."""

    lead_in: Annotated[float, _TIME]
    stage: Annotated[float, _DURATION]
    window: Annotated[float, _DURATION]
    tolerance_deg: Annotated[float, Range(0, 180, low_open=True)]
    scan_stage: Annotated[float, _DURATION]


class Kind(TypedDict, total=False):
    """A light kind of ``[kinds]``: :class:`~sims.lights.LightSpec` fields (the scenario places the light)."""

    kind: str
    intensity: Annotated[float, Range(0, 100, why="fractions of full scale at a metre: 100 saturates any sensor")]
    period: Annotated[float, _DURATION]
    duty: Annotated[float, Range(0, 1, low_open=True)]
    pattern: list[Annotated[float, _TIME]]
    phase: float


Outcome = Literal["turn", "none"]


class ByForgetting(TypedDict):
    """An expectation per forgetting setting."""

    on: Outcome
    off: Outcome


class ByPlacement(TypedDict):
    """An expectation per placement of a stage-3 copy."""

    different: Outcome | ByForgetting
    same: Outcome | ByForgetting


class Placed(TypedDict):
    """A ``relative_deg`` per placement."""

    different: float
    same: float


class _StageKeys(TypedDict):
    name: str
    light: str
    expected: Outcome | ByForgetting | ByPlacement


class StageTable(_StageKeys, total=False):
    """One stage of ``[[experiment]]``: ``kind`` and ``relative_deg`` for a stage that switches a light on."""

    kind: str
    relative_deg: float | Placed
    switch: Literal["on", "off"]


class Experiment(TypedDict):
    """One ``[[experiment]]``."""

    number: int
    stages: Annotated[list[StageTable], NonEmpty()]


#: a range ``[low, high]`` of a value a family draws (the two numbers and their order are checked by
#: :class:`sims.family.Family`)
Bounds = Annotated[list[float], NonEmpty()]


class FamilyTable(TypedDict, total=False):
    """``[family]``: the ranges a family of fair scenarios draws this scenario's values from (see
    :mod:`sims.family`): ranges of ``[world]``, ``[timing]`` and ``[kinds.K]`` values under the same
    keys, each light's ``bearing_offset_deg``, the flashing kinds' ``flash_phase``, the probability of the
    ``mirror`` image and the ``faster`` rules ``[first key, second key, ratio]``."""

    world: dict[str, Bounds]
    timing: dict[str, Bounds]
    kinds: dict[str, dict[str, Bounds]]
    bearing_offset_deg: Bounds
    flash_phase: Bounds
    mirror: Annotated[float, _FRACTION]
    faster: list[list[str | float]]


class _Table1Tables(TypedDict):
    world: World
    timing: Table1Timing
    kinds: dict[str, Kind]
    experiment: Annotated[list[Experiment], NonEmpty()]


class Table1Format(_Table1Tables, total=False):
    """A Table 1 scenario file (``sims/scenarios/table1.toml``); ``[family]`` is optional."""

    family: FamilyTable


class PatternsTiming(TypedDict):
    """``[timing]`` of the pattern scenario."""

    lead_in: Annotated[float, _TIME]
    segment: Annotated[float, _DURATION]
    window: Annotated[float, _DURATION]
    jitter: Annotated[list[Annotated[float, Range(0, 10, why="seconds of jitter in a sample period of at most 10")]], NonEmpty()]
    forgetting: bool


class Patterns(TypedDict):
    """``[patterns]``: flash codes (``"SSLL"``) shown in ``sequence``, with their durations in seconds."""

    short: Annotated[float, _DURATION]
    long: Annotated[float, _DURATION]
    gap: Annotated[float, _TIME]
    codes: dict[str, str]
    sequence: Annotated[list[str], NonEmpty()]


class PatternsFormat(TypedDict):
    """The pattern scenario file (``sims/scenarios/patterns.toml``)."""

    world: World
    timing: PatternsTiming
    patterns: Patterns


#: The scenario formats, by the name of the shipped file that has each.
FORMATS: dict[str, type[Any]] = {"table1": Table1Format, "patterns": PatternsFormat}


def tables(name: str) -> list[str]:
    """The tables of the scenario format ``name`` (the first parts of its ``--set`` keys).

    >>> tables("table1")
    ['world', 'timing', 'kinds', 'experiment', 'family']
    """
    return list(typing.get_type_hints(FORMATS[name]))


def scenario_path(name: str) -> Path:
    """The shipped scenario file ``name`` (``"table1"`` or ``"patterns"``)."""
    path = SCENARIOS / f"{name}.toml"
    if not path.exists():
        shipped = sorted(p.stem for p in SCENARIOS.glob("*.toml"))
        raise ValueError(f"no scenario {name!r}; shipped scenarios: {', '.join(shipped)}")
    return path


def apply_overrides(data: dict[str, Any], overrides: Sequence[str | Assignment]) -> dict[str, Any]:
    """A copy of ``data`` with each override (``KEY=VALUE`` text or an :class:`~sims.settings.Assignment`)
    applied at its dotted key (see the module docstring).

    >>> apply_overrides({"world": {"noise_lsb": 1.0}}, ["world.noise_lsb=0.5"])
    {'world': {'noise_lsb': 0.5}}
    >>> apply_overrides({"world": {"noise_lsb": 1.0}}, ["world.noise=0.5"])
    Traceback (most recent call last):
    ...
    sims.settings.SettingsError: --set: world.noise: unknown key; valid keys: noise_lsb
    """
    result = copy.deepcopy(data)
    for override in overrides:
        given = override if isinstance(override, Assignment) else assignment(override)
        parts = given.key.split(".")
        node: Any = result
        for depth, part in enumerate(parts):
            key, inside = ".".join(parts[: depth + 1]), ".".join(parts[:depth]) or "the scenario"
            if isinstance(node, list):
                if not part.isdigit() or int(part) >= len(node):
                    problem = f"{inside} is a list of {len(node)}; use an index from 0 to {len(node) - 1}"
                    raise SettingsError(key, problem, given.where)
                index: Any = int(part)
            elif isinstance(node, dict):
                if part not in node:
                    what = "table" if depth == 0 else "key"
                    raise SettingsError(key, f"unknown {what}; valid {what}s: {', '.join(node)}", given.where)
                index = part
            else:
                raise SettingsError(key, f"{inside} is a value, not a table", given.where)
            if depth == len(parts) - 1:
                node[index] = copy.deepcopy(given.value)
            else:
                node = node[index]
    return result


def validate(
    data: Any, name: str = "table1", source: str = "scenario", overrides: Sequence[Assignment] = ()
) -> dict[str, Any]:
    """``data`` checked against the scenario format ``name`` (:data:`FORMATS`): the checked data, or a
    :class:`~sims.settings.SettingsError` naming the key and the ``--set`` that gave it (else ``source``).

    >>> validate({"world": {}}, "patterns")
    Traceback (most recent call last):
    ...
    sims.settings.SettingsError: scenario: timing: missing table; the file needs world, timing, patterns
    """
    try:
        checked = check_table("", data, FORMATS[name])
        scenario = Scenario(checked, source)
        if "experiment" in checked:
            scenario.variants()  # the stages' meaning: lights switched on and off in order, kinds known
    except SettingsError as error:
        by = [o for o in overrides if _within(error.key, o.key) or _within(o.key, error.key)]
        raise error.came_in_by(by[-1].where if by else source) from None
    return checked


def _within(key: str, prefix: str) -> bool:
    return key == prefix or key.startswith(prefix + ".")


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
    """One run of an experiment: its lights (with their schedules, each placed relative to the robot at its
    switch-on), its stages, and when it ends (s)."""

    experiment: int
    placement: str | None
    lights: tuple[LightSpec, ...]
    stages: tuple[Stage, ...]
    end: float


def _pick(value: Any, key: str, where: str, valid: Sequence[str]) -> Any:
    if not isinstance(value, dict):
        return value
    if key not in value:
        raise SettingsError(where, f"no entry for {key!r}; give one for each of {', '.join(valid)}")
    return value[key]


class Scenario:
    """A loaded scenario: its data (checked, overrides applied) and what is built from it."""

    def __init__(self, data: dict[str, Any], source: str) -> None:
        self.data = data
        self.source = source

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
        self,
        kind: str,
        relative_deg: float,
        schedule: tuple[tuple[float, float], ...],
        name: str,
        key: str = "kind",
    ) -> LightSpec:
        """A light of the named ``kind`` (given at ``key``, for errors), placed at each switch-on
        ``relative_deg`` from the robot's true heading, ``world.distance`` from it
        (:attr:`~sims.lights.LightSpec.relative_deg`)."""
        kinds = self.data.get("kinds", {})
        if kind not in kinds:
            raise SettingsError(key, f"no light kind {kind!r}; kinds: {', '.join(kinds)}")
        try:
            return LightSpec.from_dict(
                {
                    "intensity": float(self.world["intensity"]),
                    **kinds[kind],
                    "relative_deg": float(relative_deg),
                    "distance": float(self.world["distance"]),
                    "schedule": schedule,
                    "name": name,
                }
            )
        except ValueError as error:
            raise SettingsError(f"kinds.{kind}", str(error)) from error

    def variants(self) -> list[Variant]:
        """Every run of every ``[[experiment]]``: one per placement where a stage has placements."""
        runs = []
        for index, experiment in enumerate(self.data.get("experiment", [])):
            stages = experiment["stages"]
            placed = any(isinstance(stage.get("relative_deg"), dict) for stage in stages)
            for placement in PLACEMENTS if placed else (None,):
                runs.append(self._variant(index, int(experiment["number"]), placement, stages))
        return runs

    def _variant(
        self, index: int, number: int, placement: str | None, stages: Sequence[Mapping[str, Any]]
    ) -> Variant:
        lead_in, gap = float(self.timing["lead_in"]), float(self.timing["stage"])
        names: list[str] = []
        switched: dict[str, list[float]] = {}
        placed: dict[str, tuple[str, float, str]] = {}
        events = []
        for k, stage in enumerate(stages):
            key = f"experiment.{index}.stages.{k}"
            time = lead_in + k * gap
            name, switch = str(stage["light"]), str(stage.get("switch", "on"))
            if switch == "on":
                if name in placed:
                    raise SettingsError(key, f"light {name!r} is switched on twice")
                missing = [field for field in ("kind", "relative_deg") if field not in stage]
                if missing:
                    raise SettingsError(f"{key}.{missing[0]}", "missing; a stage that switches a light on "
                                        "needs kind and relative_deg")  # fmt: skip
                bearing = float(_pick(stage["relative_deg"], placement or "", f"{key}.relative_deg", PLACEMENTS))
                placed[name] = (str(stage["kind"]), bearing, f"{key}.kind")
                names.append(name)
                switched[name] = [time, math.inf]
            else:
                if name not in switched or switched[name][1] != math.inf:
                    raise SettingsError(key, f"light {name!r} is switched off before it is switched on")
                switched[name][1] = time
            expected = stage["expected"]
            if isinstance(expected, dict) and set(expected) <= set(PLACEMENTS):
                expected = _pick(expected, placement or "", f"{key}.expected", PLACEMENTS)
            by_forgetting = {f: str(_pick(expected, f, f"{key}.expected", ("on", "off"))) for f in ("on", "off")}
            events.append(Stage(k + 1, str(stage["name"]), names.index(name), switch, time, by_forgetting))
        lights = tuple(
            self.light(placed[name][0], placed[name][1], ((switched[name][0], switched[name][1]),), name, placed[name][2])
            for name in names
        )
        return Variant(number, placement, lights, tuple(events), lead_in + len(stages) * gap)

    def make_world(
        self,
        lights: Sequence[Sequence[LightSpec]],
        seeds: Sequence[int],
        *,
        device: torch.device | str | None = None,
    ) -> LightWorld:
        """The batched world: world ``b`` holds ``lights[b]`` and seed ``seeds[b]``."""
        return make_world([self] * len(seeds), lights, seeds, device=device)


def make_world(
    scenarios: Sequence[Scenario],
    lights: Sequence[Sequence[LightSpec]],
    seeds: Sequence[int],
    *,
    device: torch.device | str | None = None,
) -> LightWorld:
    """One batched world of runs of several scenarios: world ``b`` has the ``[world]`` values of
    ``scenarios[b]`` (its noise, ambient light, wheel noise and sampling jitter; the robot's geometry
    and the sample period must be the same in all), holds ``lights[b]`` and has seed ``seeds[b]``.

    >>> shipped, noisy = load_scenario(), load_scenario(overrides=["world.noise_lsb=2"])
    >>> make_world([shipped, noisy], [[], []], [0, 1]).noise_lsb.tolist()
    [1.0, 2.0]
    """
    worlds = [scenario.world for scenario in scenarios]
    periods = {float(w["sample_period"]) for w in worlds}
    if len(periods) != 1:
        raise ValueError(f"the runs of one batch need one sample period, got {sorted(periods)}")
    drives = [
        DifferentialDrive(
            wheel_base=float(w["wheel_base"]), max_speed=float(w["max_speed"]), wheel_noise=float(w["wheel_noise"])
        )
        for w in worlds
    ]
    sensors = [
        LightSensors(
            lobe_exponent=float(w["lobe_exponent"]),
            falloff_distance=float(w["falloff_distance"]),
            ambient=float(w["ambient"]),
            noise_lsb=float(w["noise_lsb"]),
        )
        for w in worlds
    ]
    return LightWorld(
        lights,
        seeds=list(seeds),
        drive=drives,
        sensors=sensors,
        sample_period=periods.pop(),
        sample_jitter=[float(w["sample_jitter"]) for w in worlds],
        device=device,
    )


def fixed_lights(variant: Variant, layout: str = "start") -> tuple[LightSpec, ...]:
    """The lights of ``variant`` standing still in a world that does not move them (the emulator's).

    ``"start"``: each light at its ``relative_deg`` from the robot's starting heading. ``"chain"``: each
    light switched on stands ``relative_deg`` further round from the light switched on before it (the
    first from the starting heading), as a lab lays Table 1 out for a robot that turns to face each light
    in turn: with the shipped Experiment 1, A at 90 degrees, B at 180 and C at -90, so that a robot that
    faced each light meets the next one on its left sensor.

    >>> variant = load_scenario().variants()[0]
    >>> [light.bearing_deg for light in fixed_lights(variant)], [light.bearing_deg for light in fixed_lights(variant, "chain")]
    ([90.0, 90.0, 90.0], [90.0, 180.0, -90.0])
    """
    if layout not in LAYOUTS:
        raise ValueError(f"unknown layout {layout!r}; valid layouts: {', '.join(LAYOUTS)}")
    bearing, lights = 0.0, []
    for light in variant.lights:  # in the order they are switched on
        relative = float(light.relative_deg or 0.0)
        bearing = relative if layout == "start" else wrap_angle(bearing + relative, 360.0)
        lights.append(replace(light, relative_deg=None, bearing_deg=bearing))
    return tuple(lights)


def load_scenario(
    path: str | Path | None = None, overrides: Sequence[str | Assignment] = (), *, name: str = "table1"
) -> Scenario:
    """Read a scenario file (default: the shipped ``name``), apply ``overrides`` and check the result
    against the format ``name`` (:func:`validate`).

    Raises:
        SettingsError: the file cannot be read or is not TOML, an override names no key of it, or a value
            is refused (naming the key, and the file or the ``--set`` that gave it).
    """
    file = Path(path) if path is not None else scenario_path(name)
    source = f"scenario file {str(file)!r}"
    assignments = [o if isinstance(o, Assignment) else assignment(o) for o in overrides]
    data = read_toml(read_file(file, source), source)
    return Scenario(validate(apply_overrides(data, assignments), name, source, assignments), str(file))
