"""The settings of the neotaxis system and of the commands that run it: one typed object, one validator.

:class:`Settings` holds four tables; every key is optional and a key left out keeps its default:

``[daemon]`` (:class:`DaemonSettings`)
    ``port`` (the serial URL), ``baudrate`` (9600), ``log`` (a JSON Lines file), ``checkpoint`` (a file),
    ``checkpoint_every`` (seconds, 10), ``seed`` (of the filters' initial weights, 0).
``[link]`` (:class:`LinkSettings`)
    the serial robot's link settings: ``handshake_timeout_s``, ``open_timeout_s``, ``read_timeout_s``,
    ``stale_periods`` (more than 1), ``down_after_s`` (more than the robot's sample period, checked at
    the handshake) (see :class:`bridge.serial_robot.SerialRobot`).
``[system]``
    any field of :class:`neotorch.neotaxis.NeotaxisConfig` (``network``, ``forgetting``, ``threshold``...).
``[agent]``
    any field of :class:`neotorch.neotaxis.agent.AgentConfig`; ``turn_rate_dps`` is the robot's turning rate at
    full turning speed, a calibration of the robot.

**Where values come from**, each overriding the one before: the command's defaults (:class:`Settings`'s own
for ``run``; ``experiment`` starts from its ``--profile``, ``demo`` from the emulated robot's turning
rate), the configuration file (``--config FILE.toml``), each ``--set KEY=VALUE`` in the order given, and
the command's own flags, which are shorthands for keys (``--network`` is ``system.network``, ``--port``
is ``daemon.port``). Every command that runs the system (``experiment``, ``run``, ``demo``, ``replay``)
reads them through :func:`read_settings`, so a value is accepted or refused, with the same message,
whichever door it came in by and whichever command it was given to.

**A --set value** is read as a TOML value (:func:`parse_value`): ``2`` is an integer, ``0.5`` a number,
``true`` a boolean, ``[1, 2]`` a list, ``"text"`` a string; text that is no TOML value is taken as a
bare string (``--set system.network=som``), so a file name or URL needs no quotes, but a string that
reads as another type does (``--set 'daemon.log="true"'``). The value then goes through the validator
exactly as the same value written in the file would. A key whose table is not one of the four is a
scenario key (``world.noise_lsb``, ``timing.stage``, ``experiment.0.stages.1.kind``: see
:mod:`sims.scenario`), for the commands that run a scenario.

**The validator** (:func:`check`) reads what is expected from the type hints of the settings classes
(and of the scenario format): an unknown table or key is refused with the valid names; a boolean is
never taken for a number; an integer is accepted where a number is expected (and becomes one); numbers
are finite (NaN and the infinities are refused: they pass every range check written as "not below" and
overflow timers); bounds written as ``Annotated[float, Range(...)]`` are checked and stated. Settings that
would make the robot unsafe or the link unusable have bounds by meaning, each with its reason in the
message: the baud rate (:data:`BAUD`), the link's timeouts (:class:`LinkSettings`) and the agent's turning
rate (:data:`LIBRARY_BOUNDS`). Then the
table's class checks its values together (``confirm <= span``), once, and what it refuses is reported
under the table's name.

**Adding a setting or a bound**: a setting is a field of its table's class with a type hint; a bound is
``Annotated[T, Range(low, high, low_open=..., high_open=..., why="...")]`` on that hint (the messages
state it, and ``why`` after it; :class:`DaemonSettings` and :class:`LinkSettings` show how), a list that
must not be empty ``Annotated[list[T], NonEmpty()]``. A bound on a setting whose class is the library's
(``[agent]``'s :class:`~neotorch.neotaxis.AgentConfig`, which cannot import this module) goes in
:data:`LIBRARY_BOUNDS` and is checked the same way on every door but the Python one. A scenario table is a ``TypedDict`` of
:mod:`sims.scenario` (its keys required; optional ones in a ``total=False`` class), checked by the same
:func:`check`. The dataclass tables also check themselves where they are made, so the Python door
(``DaemonSettings(baudrate=0)``) refuses what the file and ``--set`` refuse.

**Errors** are :class:`SettingsError`, one line: ``WHERE: KEY: PROBLEM``, where ``WHERE`` is the door
(``--set``, a flag such as ``--network``, ``configuration file 'run.toml'``) and ``PROBLEM`` says what
was expected and what came: ``--set: system.tau: expected a number (float), got 'abc' (str)``. The
text from ``KEY`` on is the same on every door.

Example:
    >>> resolved = resolve(Settings(), config_text='[system]\\nnetwork = "som"\\n',
    ...                    assignments=[assignment("agent.settle=2"), assignment("system.tau=5")])
    >>> resolved.settings.system.network, resolved.settings.system.tau, resolved.settings.agent.settle
    ('som', 5.0, 2.0)
    >>> resolve(Settings(), assignments=[assignment("system.tau=abc")])
    Traceback (most recent call last):
    ...
    sims.settings.SettingsError: --set: system.tau: expected a number (float), got 'abc' (str)
    >>> resolve(Settings(), config_text="[system]\\ntau = true\\n")
    Traceback (most recent call last):
    ...
    sims.settings.SettingsError: configuration file: system.tau: expected a number (float), got True (bool)
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import tomllib
import types
import typing
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Annotated, Any, Literal, NamedTuple, is_typeddict

from neotorch.neotaxis import NETWORKS, AgentConfig, NeotaxisConfig

__all__ = [
    "BAUD",
    "DEFAULT_NETWORK",
    "LIBRARY_BOUNDS",
    "NETWORK_ALIASES",
    "SEED",
    "TABLES",
    "Assignment",
    "DaemonSettings",
    "LinkSettings",
    "NonEmpty",
    "Range",
    "Resolved",
    "Settings",
    "SettingsError",
    "add_settings_flags",
    "assignment",
    "check",
    "check_baudrate",
    "check_seed",
    "network_choices",
    "network_name",
    "parse_value",
    "read_settings",
    "read_toml",
    "resolve",
    "table_hints",
    "with_values",
]

#: The network the daemon and the demo use unless told otherwise: K-means, the quick model.
DEFAULT_NETWORK = "kmeans"
#: Other names the settings and the command line accept for a network.
NETWORK_ALIASES = {"ng": "gas"}


class SettingsError(ValueError):
    """A setting that cannot be used. The message names the key and says what was expected and what came.

    Attributes:
        key: the dotted key (``system.tau``), or ``""`` when the problem is not one key's.
        problem: what is wrong with it.
        where: the door it came in by (``--set``, ``configuration file 'x.toml'``), or ``""``.
    """

    def __init__(self, key: str, problem: str, where: str = "") -> None:
        self.key, self.problem, self.where = key, problem, where
        text = f"{key}: {problem}" if key else problem
        super().__init__(f"{where}: {text}" if where else text)

    def came_in_by(self, where: str) -> SettingsError:
        """The same error, naming the door it came in by (unless it names one already)."""
        return self if self.where else SettingsError(self.key, self.problem, where)


@dataclass(frozen=True)
class Range:
    """Bounds of a number, for ``Annotated[float, Range(...)]``: ``low`` and ``high`` (``None``: no bound),
    each included unless ``low_open`` / ``high_open``; ``label`` replaces the stated bounds, ``why`` follows them.

    >>> Range(0, low_open=True).describe(), Range(0, 1, high_open=True).describe(), Range(1, 10).describe()
    ('> 0', 'in [0, 1)', 'from 1 to 10')
    """

    low: float | None = None
    high: float | None = None
    low_open: bool = False
    high_open: bool = False
    label: str = ""
    why: str = ""

    def holds(self, value: float) -> bool:
        """Whether ``value`` lies within the bounds."""
        if self.low is not None and (value <= self.low if self.low_open else value < self.low):
            return False
        return self.high is None or (value < self.high if self.high_open else value <= self.high)

    def describe(self) -> str:
        """The bounds as the messages state them."""
        if self.label:
            return self.label
        if self.high is None:
            return f"{'>' if self.low_open else '>='} {self.low:g}"
        if self.low is None:
            return f"{'<' if self.high_open else '<='} {self.high:g}"
        if not self.low_open and not self.high_open:
            return f"from {self.low:g} to {self.high:g}"
        return f"in {'(' if self.low_open else '['}{self.low:g}, {self.high:g}{')' if self.high_open else ']'}"


@dataclass(frozen=True)
class NonEmpty:
    """For ``Annotated[list[...], NonEmpty()]``: a list that must hold at least one item."""


#: The seeds the filters' and the simulated world's generators take: signed 64-bit integers.
SEED = Range(-(2**63), 2**63 - 1, label="from -2**63 to 2**63 - 1")
#: The line speeds the serial link works at (8N1, docs/protocol.md).
BAUD = Range(
    1200,
    4_000_000,
    label="from 1200 to 4000000",
    why="below 1200 baud a four-sensor frame takes longer than the three sample periods after which the link "
    "is stale; above 4 Mbaud no serial port goes",
)


def check_seed(seed: int, flag: str = "--seed") -> int:
    """``seed`` (a flag's value) if the generators take it.

    >>> check_seed(2**64)
    Traceback (most recent call last):
    ...
    sims.settings.SettingsError: --seed: expected an integer from -2**63 to 2**63 - 1, got 18446744073709551616
    """
    if not SEED.holds(seed):
        raise SettingsError(flag, f"expected an integer {SEED.describe()}, got {seed}")
    return seed


def check_baudrate(baudrate: int, flag: str = "--baud") -> int:
    """``baudrate`` (a flag's value) if the link works at it (:data:`BAUD`).

    >>> check_baudrate(10**30)
    Traceback (most recent call last):
    ...
    sims.settings.SettingsError: --baud: expected an integer from 1200 to 4000000, got 1000000000000000000000000000000 (below 1200 baud a four-sensor frame takes longer than the three sample periods after which the link is stale; above 4 Mbaud no serial port goes)
    """
    return int(check(flag, baudrate, Annotated[int, BAUD]))


@dataclass(frozen=True)
class DaemonSettings:
    """The ``[daemon]`` table.

    Args:
        port: the robot's serial URL (a device path, a pty, ``socket://127.0.0.1:PORT``).
        baudrate: line speed (9600 for the paper's robot).
        log: JSON Lines telemetry file (none: no log).
        checkpoint: file of the learned state, resumed on start (none: no checkpoints).
        checkpoint_every: seconds between periodic checkpoints (host time).
        seed: seed of the filters' initial weights.
    """

    port: str | None = None
    baudrate: Annotated[int, BAUD] = 9600
    log: str | None = None
    checkpoint: str | None = None
    checkpoint_every: Annotated[float, Range(0, low_open=True)] = 10.0
    seed: Annotated[int, SEED] = 0

    def __post_init__(self) -> None:
        _check_fields(self)


@dataclass(frozen=True)
class LinkSettings:
    """The ``[link]`` table: keyword arguments of :class:`~bridge.serial_robot.SerialRobot` (seconds)."""

    handshake_timeout_s: Annotated[
        float, Range(0, 600, low_open=True, why="a robot answers at once: ten minutes is waiting for none")
    ] = 3.0
    open_timeout_s: Annotated[float, Range(0, 86400, low_open=True, why="a day: longer is waiting for none")] = 10.0
    read_timeout_s: Annotated[
        float,
        Range(0, 1, low_open=True, why="one wait for bytes: the daemon's counters, status and checkpoints wait on it"),
    ] = 0.02
    stale_periods: Annotated[
        float,
        Range(1, 1000, low_open=True, why="a frame comes once a sample period: the link would go stale between any two"),
    ] = 3.0
    down_after_s: Annotated[
        float, Range(0, 60, low_open=True, why="a robot silent for a minute is unplugged: its port is reopened")
    ] = 1.0

    def __post_init__(self) -> None:
        _check_fields(self)


@dataclass(frozen=True)
class Settings:
    """Every setting of a run: the daemon's, the link's, the system's and the agent's (one table each)."""

    daemon: DaemonSettings = field(default_factory=DaemonSettings)
    link: LinkSettings = field(default_factory=LinkSettings)
    system: NeotaxisConfig = field(default_factory=lambda: NeotaxisConfig(network=DEFAULT_NETWORK))
    agent: AgentConfig = field(default_factory=AgentConfig)


#: The tables of :class:`Settings` (the configuration file's), by name.
TABLES: dict[str, type[Any]] = typing.get_type_hints(Settings)

#: Bounds of settings whose classes are the library's (:mod:`neotorch`, which cannot import this module):
#: table -> key -> bound, checked by the validator as if written on the field's type hint.
LIBRARY_BOUNDS: dict[str, dict[str, Range]] = {
    "agent": {
        "turn_rate_dps": Range(
            1,
            36000,
            why="the robot's turning rate times a turn: below 1 degree a second a quarter turn takes minutes "
            "(a rate near 0 makes a turn that never ends); no wheeled robot turns 100 times a second",
        ),
    },
}


def table_hints(name: str, cls: type[Any]) -> dict[str, Any]:
    """The type hints of the table ``name`` (its class ``cls``), with :data:`LIBRARY_BOUNDS` on them."""
    hints = typing.get_type_hints(cls, include_extras=True)
    for key, bound in LIBRARY_BOUNDS.get(name, {}).items():
        hints[key] = Annotated[hints[key], bound]
    return hints


def network_name(name: str) -> str:
    """The registered network called ``name`` (``ng`` is ``gas``, the Neural Gas).

    >>> network_name("ng"), network_name("som")
    ('gas', 'som')
    """
    return NETWORK_ALIASES.get(name, name)


def network_choices() -> list[str]:
    """Every name ``--network`` accepts: the registered networks and their aliases."""
    return [*NETWORKS, *NETWORK_ALIASES]


# ---------------------------------------------------------------------------------------------------------
# The validator


_SCALARS = {bool: "a boolean", int: "an integer", float: "a number (float)", str: "a string"}


def _members(hint: Any) -> tuple[Any, ...] | None:
    """The types of a union hint other than ``None`` (TOML has no null), or ``None`` if it is not one."""
    if isinstance(hint, types.UnionType) or typing.get_origin(hint) is typing.Union:
        return tuple(t for t in typing.get_args(hint) if t is not type(None))
    return None


def _is_table(hint: Any) -> bool:
    return is_typeddict(hint) or (isinstance(hint, type) and dataclasses.is_dataclass(hint))


def _keys(hint: Any) -> list[str]:
    """The keys of a table type, in the order it declares them."""
    if is_typeddict(hint):
        return list(typing.get_type_hints(hint))
    return [f.name for f in dataclasses.fields(hint)]


def _describe(hint: Any) -> str:
    """What a value of ``hint`` is, as the messages say it."""
    if typing.get_origin(hint) is Annotated:
        base, *marks = typing.get_args(hint)
        bounds = [m.describe() for m in marks if isinstance(m, Range)]
        return " ".join([_describe(base), *bounds])
    members = _members(hint)
    if members is not None:
        return " or ".join(_describe(m) for m in members)
    if typing.get_origin(hint) is Literal:
        return "one of " + ", ".join(repr(v) for v in typing.get_args(hint))
    if _is_table(hint):
        return f"a table of {', '.join(_keys(hint))}"
    origin = typing.get_origin(hint)
    if origin in (list, tuple):
        return "a list"
    if origin is dict:
        return "a table"
    return _SCALARS.get(hint, getattr(hint, "__name__", str(hint)))


def _refuse(key: str, hint: Any, value: Any) -> SettingsError:
    return SettingsError(key, f"expected {_describe(hint)}, got {value!r} ({type(value).__name__})")


def check(key: str, value: Any, hint: Any) -> Any:
    """``value`` checked against the type ``hint``; the value as that type (an integer for a number
    becomes a float, tables become plain ``dict`` s), or a :class:`SettingsError` naming ``key``.

    The hints understood: ``bool``, ``int``, ``float``, ``str``, ``Literal[...]``, ``list[T]``,
    ``tuple[T, ...]``, ``dict[str, T]``, unions, ``Any``, a ``TypedDict`` or dataclass (a table: unknown
    keys refused, a ``TypedDict``'s required keys demanded), and ``Annotated[T, Range(...)]`` or
    ``Annotated[list[T], NonEmpty()]``.

    >>> check("world.noise_lsb", 2, float), check("timing.jitter", [0, 0.01], list[float])
    (2.0, [0.0, 0.01])
    >>> check("daemon.checkpoint_every", 0, Annotated[float, Range(0, low_open=True)])
    Traceback (most recent call last):
    ...
    sims.settings.SettingsError: daemon.checkpoint_every: expected a number (float) > 0, got 0
    >>> check("system.threshold", float("nan"), float)
    Traceback (most recent call last):
    ...
    sims.settings.SettingsError: system.threshold: expected a number (float), got nan (float)
    """
    origin = typing.get_origin(hint)
    if origin is Annotated:
        base, *marks = typing.get_args(hint)
        try:
            checked = check(key, value, base)
        except SettingsError as error:
            raise (_refuse(key, hint, value) if error.key == key else error) from None
        for mark in marks:
            if isinstance(mark, Range) and not mark.holds(checked):
                why = f" ({mark.why})" if mark.why else ""
                raise SettingsError(key, f"expected {_describe(hint)}, got {value!r}{why}")
            if isinstance(mark, NonEmpty) and not checked:
                raise SettingsError(key, f"expected {_describe(base)} of at least one item, got {value!r}")
        return checked
    if hint is Any:
        return value
    members = _members(hint)
    if members is not None:
        if value is None and type(None) in typing.get_args(hint):
            return None  # only the Python door can give it (TOML has no null): "unset", as the default
        return _check_union(key, value, hint, members)
    if origin is Literal:
        if value in typing.get_args(hint) and not isinstance(value, bool | dict | list):
            return value
        raise _refuse(key, hint, value)
    if _is_table(hint):
        return check_table(key, value, hint)
    if origin in (list, tuple):
        if not isinstance(value, list):
            raise _refuse(key, hint, value)
        item = typing.get_args(hint)[0]
        items = [check(f"{key}.{k}", v, item) for k, v in enumerate(value)]
        return tuple(items) if origin is tuple else items
    if origin is dict:
        if not isinstance(value, dict):
            raise _refuse(key, hint, value)
        item = typing.get_args(hint)[1]
        return {k: check(f"{key}.{k}", v, item) for k, v in value.items()}
    return _check_scalar(key, value, hint)


def _check_scalar(key: str, value: Any, hint: Any) -> Any:
    if hint is bool and isinstance(value, bool):
        return value
    if hint is int and isinstance(value, int) and not isinstance(value, bool):
        return value
    if hint is float and isinstance(value, int | float) and not isinstance(value, bool):
        try:
            number = float(value)
        except OverflowError:  # an integer beyond any float
            number = math.inf
        if math.isfinite(number):
            return number
    if hint is str and isinstance(value, str):
        return value
    raise _refuse(key, hint, value)


def _check_union(key: str, value: Any, hint: Any, members: tuple[Any, ...]) -> Any:
    """A value of one of ``members``: a table goes to the table type whose keys hold all of its keys, a
    list to the list type, anything else to the first scalar type that takes it."""
    if isinstance(value, dict):
        tables = [m for m in members if _is_table(m)] or [m for m in members if typing.get_origin(m) is dict]
        fitting = [m for m in tables if not _is_table(m) or set(value) <= set(_keys(m))]
        if len(fitting) == 1 or (len(tables) == 1 and not fitting):
            return check(key, value, (fitting or tables)[0])
    elif isinstance(value, list):
        lists = [m for m in members if typing.get_origin(m) in (list, tuple)]
        if len(lists) == 1:
            return check(key, value, lists[0])
    else:
        for member in members:
            if _is_table(member) or typing.get_origin(member) in (list, tuple, dict):
                continue
            try:
                return check(key, value, member)
            except SettingsError:
                continue
    raise _refuse(key, hint, value)


def check_table(key: str, value: Any, cls: Any) -> dict[str, Any]:
    """The keys of the table ``value`` (at ``key``; ``""`` for a whole document) checked against the fields
    of ``cls`` (a ``TypedDict`` or a dataclass): a ``dict`` of the checked values.

    >>> check_table("daemon", {"chekpoint": "run.pt"}, DaemonSettings)
    Traceback (most recent call last):
    ...
    sims.settings.SettingsError: daemon.chekpoint: unknown key; valid keys: port, baudrate, log, checkpoint, checkpoint_every, seed
    """
    if not isinstance(value, dict):
        problem = f"expected a table ([{key}]), got {value!r}" if "." not in key else None
        raise SettingsError(key, problem) if problem else _refuse(key, cls, value)
    hints = typing.get_type_hints(cls, include_extras=True)
    names = _keys(cls)
    required = [name for name in names if name in getattr(cls, "__required_keys__", ())]
    missing = [name for name in required if name not in value]
    if missing and not key:  # a whole document: a missing table says more than what is in the others
        raise SettingsError(missing[0], f"missing table; the file needs {', '.join(required)}")
    checked = {}
    for name, item in value.items():
        where = f"{key}.{name}" if key else name
        if name not in hints:
            what = "key" if key else "table"
            raise SettingsError(where, f"unknown {what}; valid {what}s: {', '.join(names)}")
        checked[name] = check(where, item, hints[name])
    if missing:
        raise SettingsError(f"{key}.{missing[0]}", f"missing key; {key} needs {', '.join(required)}")
    return checked


def _check_fields(instance: Any) -> None:
    """Check every field of a frozen settings dataclass where it is made (the Python door), converting in place."""
    hints = typing.get_type_hints(type(instance), include_extras=True)
    for f in dataclasses.fields(instance):
        object.__setattr__(instance, f.name, check(f.name, getattr(instance, f.name), hints[f.name]))


# ---------------------------------------------------------------------------------------------------------
# Reading the doors


def parse_value(text: str) -> Any:
    """A ``--set`` value: the TOML value ``text`` (``2``, ``0.5``, ``true``, ``[1, 2]``, ``"x"``,
    ``{ a = 1 }``), or the text itself (a bare string) when it is not one.

    >>> parse_value("0.5"), parse_value("false"), parse_value("som"), parse_value('"true"')
    (0.5, False, 'som', 'true')
    """
    try:
        return tomllib.loads(f"v = {text}")["v"]
    except tomllib.TOMLDecodeError:
        return text
    except RecursionError:
        raise SettingsError("", f"value {text[:40]!r}...: nested too deeply") from None


def read_toml(text: str, what: str) -> dict[str, Any]:
    """The TOML document ``text`` (``what`` names it in errors)."""
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as error:
        raise SettingsError("", f"not valid TOML: {error}", what) from error
    except RecursionError:
        raise SettingsError("", "not valid TOML: nested too deeply", what) from None


def read_file(path: str | Path, what: str) -> str:
    """The text of the file ``path`` (``what`` names it in errors)."""
    try:
        return Path(path).read_text(encoding="utf-8")
    except FileNotFoundError as error:
        raise SettingsError("", "not found", what) from error
    except (OSError, UnicodeDecodeError) as error:
        raise SettingsError("", f"cannot be read ({error})", what) from error


@dataclass(frozen=True)
class Assignment:
    """One ``KEY=VALUE`` of the command line.

    Attributes:
        key: the dotted key (``system.tau``).
        value: the value, as :func:`parse_value` read it (or as the flag gave it).
        text: ``KEY=VALUE`` as written (what is handed on to another process).
        where: the door: ``--set`` or the flag it came from.
    """

    key: str
    value: Any
    text: str
    where: str = "--set"

    @property
    def table(self) -> str:
        """The first part of the key: the table it sets."""
        return self.key.partition(".")[0]


def assignment(text: str, where: str = "--set") -> Assignment:
    """The :class:`Assignment` written ``KEY=VALUE``.

    >>> assignment("world.noise_lsb=2")
    Assignment(key='world.noise_lsb', value=2, text='world.noise_lsb=2', where='--set')
    """
    key, sep, value = text.partition("=")
    if not sep or not key.strip():
        raise SettingsError("", f"{text!r}: expected KEY=VALUE, e.g. system.tau=5 or world.noise_lsb=2", where)
    return Assignment(key.strip(), parse_value(value.strip()), text, where)


class Resolved(NamedTuple):
    """What :func:`resolve` made of the doors.

    Attributes:
        settings: the resolved :class:`Settings`.
        scenario: the assignments to scenario keys, in order (for :func:`sims.scenario.load_scenario`).
        given: each settings key given by the file, ``--set`` or a flag -> the door it came in by last.
    """

    settings: Settings
    scenario: tuple[Assignment, ...]
    given: Mapping[str, str]


def resolve(
    base: Settings,
    *,
    config: str | Path | None = None,
    config_text: str | None = None,
    assignments: Sequence[Assignment] = (),
    scenario_tables: Sequence[str] = (),
) -> Resolved:
    """``base`` with the configuration file ``config`` (or the document ``config_text``) and then the
    ``assignments`` applied, every value checked once and every table's class built once.

    Args:
        scenario_tables: the tables of the command's scenario; an assignment to one of them is handed back
            (:attr:`Resolved.scenario`), to any other table than these and :data:`TABLES` refused.

    Raises:
        SettingsError: naming the key, and the door it came in by.
    """
    raw: dict[str, dict[str, tuple[Any, str]]] = {name: {} for name in TABLES}
    if config is not None or config_text is not None:
        what = f"configuration file {str(config)!r}" if config is not None else "configuration file"
        data = read_toml(read_file(config, what) if config is not None else config_text or "", what)
        for name, table in data.items():
            if name not in TABLES:
                raise SettingsError(name, f"unknown table; valid tables: {', '.join(TABLES)}", what)
            if not isinstance(table, dict):
                raise SettingsError(name, f"expected a table ([{name}]), got {table!r}", what)
            raw[name].update({key: (value, what) for key, value in table.items()})
    scenario = []
    for one in assignments:
        if one.table in TABLES:
            raw[one.table][one.key.partition(".")[2]] = (one.value, one.where)
        elif one.table in scenario_tables:
            scenario.append(one)
        else:
            valid = ", ".join([*TABLES, *scenario_tables])
            raise SettingsError(one.key, f"unknown table {one.table!r}; valid tables: {valid}", one.where)
    changes = {}
    for name, cls in TABLES.items():
        hints = table_hints(name, cls)
        names = [f.name for f in dataclasses.fields(cls)]
        typed = {}
        for key, (value, where) in raw[name].items():
            if key not in hints:
                raise SettingsError(f"{name}.{key}", f"unknown key; valid keys: {', '.join(names)}", where)
            try:
                typed[key] = check(f"{name}.{key}", value, hints[key])
            except SettingsError as error:
                raise error.came_in_by(where) from None
        if isinstance(typed.get("network"), str):
            typed["network"] = network_name(typed["network"])
        if typed:
            try:
                changes[name] = replace(getattr(base, name), **typed)
            except ValueError as error:  # the table's own class refused the values together: name their doors
                doors = ", ".join(dict.fromkeys(where for _, where in raw[name].values() if where))
                raise SettingsError(name, str(error), doors) from error
    given = {f"{name}.{key}": where for name in TABLES for key, (_, where) in raw[name].items()}
    return Resolved(replace(base, **changes), tuple(scenario), given)


def with_values(base: Settings, values: Mapping[str, Any]) -> Settings:
    """``base`` with the dotted keys of ``values`` set, through the same validator (the Python door).

    >>> with_values(Settings(), {"system.network": "ng", "daemon.port": "/dev/ttyUSB0"}).system.network
    'gas'
    """
    assignments = [Assignment(key, value, f"{key}={value!r}", "") for key, value in values.items()]
    return resolve(base, assignments=assignments).settings


# ---------------------------------------------------------------------------------------------------------
# The command line


def add_settings_flags(parser: argparse.ArgumentParser, *, scenario: bool = False) -> None:
    """``--config FILE.toml`` and ``--set KEY=VALUE`` (repeatable), for a command that runs the system."""
    parser.add_argument(
        "--config", type=Path, metavar="FILE.toml", help="settings file: [daemon], [link], [system], [agent]"
    )
    keys = "system.KEY, agent.KEY, daemon.KEY, link.KEY" + (", or a scenario key (world.noise_lsb)" if scenario else "")
    parser.add_argument(
        "--set",
        dest="settings",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help=f"one value, read as a TOML value: {keys}; repeatable, later ones win",
    )


def read_settings(
    args: argparse.Namespace,
    base: Settings,
    *,
    flags: Mapping[str, tuple[str, Any]] | None = None,
    scenario_tables: Sequence[str] = (),
) -> Resolved:
    """The settings of a command line (:func:`add_settings_flags`): ``base``, then ``--config``, then each
    ``--set``, then the command's own ``flags`` (key -> ``(flag, value)``; a value of ``None`` was not given).
    """
    assignments = [assignment(text) for text in args.settings]
    for key, (flag, value) in (flags or {}).items():
        if value is not None:
            assignments.append(Assignment(key, value, f"{key}={value}", flag))
    return resolve(base, config=args.config, assignments=assignments, scenario_tables=scenario_tables)
