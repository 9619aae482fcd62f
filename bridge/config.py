"""The bridge daemon's configuration file (TOML, read with the standard library's :mod:`tomllib`).

Four tables, every key optional; a key left out keeps its default:

``[daemon]``
    ``port`` (the serial URL), ``baudrate`` (9600), ``log`` (a JSON Lines file), ``checkpoint`` (a file),
    ``checkpoint_every`` (seconds, 10), ``seed`` (of the filters' initial weights, 0).
``[link]``
    the serial robot's link settings: ``handshake_timeout_s``, ``open_timeout_s``, ``read_timeout_s``,
    ``stale_periods`` (more than 1), ``down_after_s`` (more than the robot's sample period, checked at
    the handshake) (see :class:`bridge.serial_robot.SerialRobot`).
``[system]``
    any field of :class:`neotorch.neotaxis.NeotaxisConfig` (``network``, ``forgetting``, ``threshold``...).
``[agent]``
    any field of :class:`neotorch.neotaxis.AgentConfig`; ``turn_rate_dps`` is the robot's turning rate at
    full turning speed, a calibration of the robot.

Validation: an unknown table or key, or a value of the wrong type, is a :class:`ConfigError` naming
the key (``system.threshold``) with what was expected and what came, and listing the valid keys. An
integer is accepted where a float is expected; a boolean is never taken for a number, nor is NaN.
Values the settings themselves refuse (a negative settle time) are reported under the table's name.

The command line's flags override the file (:func:`with_overrides`).

Example:
    >>> config = parse_config('[system]\\nnetwork = "kmeans"\\n[agent]\\nsettle = 2\\n')
    >>> config.system.network, config.agent.settle, config.daemon.checkpoint_every
    ('kmeans', 2.0, 10.0)
    >>> parse_config('[system]\\nthreshold = "high"\\n')
    Traceback (most recent call last):
    ...
    bridge.config.ConfigError: system.threshold: expected a number (float), got 'high' (str)
    >>> parse_config('[daemon]\\nchekpoint = "run.pt"\\n')
    Traceback (most recent call last):
    ...
    bridge.config.ConfigError: daemon.chekpoint: unknown key; valid keys: port, baudrate, log, checkpoint, checkpoint_every, seed
"""

from __future__ import annotations

import dataclasses
import math
import tomllib
import types
import typing
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import torch

from neotorch.neotaxis import Neotaxis, NeotaxisConfig
from neotorch.neotaxis.agent import AgentConfig

__all__ = [
    "DEFAULT_NETWORK",
    "NETWORK_ALIASES",
    "Config",
    "ConfigError",
    "DaemonSettings",
    "LinkSettings",
    "build_system",
    "check_seed",
    "load_config",
    "network_name",
    "parse_config",
    "with_overrides",
]

#: The network the daemon and the demo use unless told otherwise: K-means, the quick model.
DEFAULT_NETWORK = "kmeans"
#: Other names the command line accepts for a network.
NETWORK_ALIASES = {"ng": "gas"}


class ConfigError(ValueError):
    """A configuration file that cannot be used; the message names the file's key."""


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
    baudrate: int = 9600
    log: str | None = None
    checkpoint: str | None = None
    checkpoint_every: float = 10.0
    seed: int = 0

    def __post_init__(self) -> None:
        if self.baudrate <= 0:
            raise ValueError(f"baudrate must be a positive integer, got {self.baudrate}")
        if not self.checkpoint_every > 0:
            raise ValueError(f"checkpoint_every must be > 0 seconds, got {self.checkpoint_every}")


@dataclass(frozen=True)
class LinkSettings:
    """The ``[link]`` table: keyword arguments of :class:`~bridge.serial_robot.SerialRobot`."""

    handshake_timeout_s: float = 3.0
    open_timeout_s: float = 10.0
    read_timeout_s: float = 0.02
    stale_periods: float = 3.0
    down_after_s: float = 1.0

    def __post_init__(self) -> None:
        for field in dataclasses.fields(self):
            value = getattr(self, field.name)
            if not value > 0:
                raise ValueError(f"{field.name} must be > 0, got {value}")
        if not self.stale_periods > 1:
            raise ValueError(
                f"stale_periods must be > 1 (a frame comes once a sample period: the link would go stale "
                f"between any two frames), got {self.stale_periods}"
            )


@dataclass(frozen=True)
class Config:
    """The whole configuration: the daemon's, the link's, the system's and the agent's settings."""

    daemon: DaemonSettings = dataclasses.field(default_factory=DaemonSettings)
    link: LinkSettings = dataclasses.field(default_factory=LinkSettings)
    system: NeotaxisConfig = dataclasses.field(default_factory=lambda: NeotaxisConfig(network=DEFAULT_NETWORK))
    agent: AgentConfig = dataclasses.field(default_factory=AgentConfig)


_TABLES: dict[str, type[Any]] = {
    "daemon": DaemonSettings,
    "link": LinkSettings,
    "system": NeotaxisConfig,
    "agent": AgentConfig,
}
_WHAT = {bool: "a boolean", int: "an integer", float: "a number (float)", str: "a string"}


def network_name(name: str) -> str:
    """The registered network called ``name`` (``ng`` is ``gas``, the Neural Gas).

    >>> network_name("ng"), network_name("som")
    ('gas', 'som')
    """
    return NETWORK_ALIASES.get(name, name)


def _allowed(hint: Any) -> tuple[type, ...]:
    """The plain types a field's hint admits (``float | None`` admits ``float``; TOML has no null)."""
    if isinstance(hint, types.UnionType) or typing.get_origin(hint) is typing.Union:
        return tuple(t for t in typing.get_args(hint) if t is not type(None))
    return (hint,)


def _checked(key: str, value: Any, hint: Any) -> Any:
    """``value`` as the field's type (an integer for a float), or a :class:`ConfigError` naming ``key``."""
    allowed = _allowed(hint)
    for kind in allowed:
        if kind is bool and isinstance(value, bool):
            return value
        if kind is int and isinstance(value, int) and not isinstance(value, bool):
            return value
        if kind is float and isinstance(value, int | float) and not isinstance(value, bool) and not math.isnan(value):
            return float(value)  # NaN is refused: it would pass every range check written as "not below"
        if kind is str and isinstance(value, str):
            return value
    expected = " or ".join(_WHAT.get(kind, kind.__name__) for kind in allowed)
    raise ConfigError(f"{key}: expected {expected}, got {value!r} ({type(value).__name__})")


def _section(name: str, table: Any, base: Any) -> Any:
    """``base`` with the keys of ``table`` (the file's ``[name]``) checked and applied."""
    if not isinstance(table, dict):
        raise ConfigError(f"{name}: expected a table ([{name}]), got {table!r}")
    cls = type(base)
    hints = typing.get_type_hints(cls)
    names = [field.name for field in dataclasses.fields(cls)]
    changes = {}
    for key, value in table.items():
        if key not in hints:
            raise ConfigError(f"{name}.{key}: unknown key; valid keys: {', '.join(names)}")
        changes[key] = _checked(f"{name}.{key}", value, hints[key])
    if isinstance(changes.get("network"), str):
        changes["network"] = network_name(changes["network"])
    try:
        return replace(base, **changes)
    except ValueError as error:
        raise ConfigError(f"{name}: {error}") from error


def parse_config(text: str, source: str = "<config>") -> Config:
    """The :class:`Config` of a TOML document (``source`` names it in errors).

    Raises:
        ConfigError: the text is not TOML, or a table or key is unknown or of the wrong type.
    """
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as error:
        raise ConfigError(f"{source}: not valid TOML: {error}") from error
    unknown = sorted(set(data) - set(_TABLES))
    if unknown:
        raise ConfigError(f"{unknown[0]}: unknown table; valid tables: {', '.join(_TABLES)}")
    config = Config()
    sections = {name: _section(name, data[name], getattr(config, name)) for name in _TABLES if name in data}
    return replace(config, **sections)


def load_config(path: str | Path) -> Config:
    """Read and validate the configuration file ``path``.

    Raises:
        ConfigError: the file is missing or unreadable, not TOML, or holds an unknown or ill-typed key.
    """
    try:
        text = Path(path).read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as error:
        raise ConfigError(f"configuration file {str(path)!r}: cannot be read ({error})") from error
    try:
        return parse_config(text, str(path))
    except ConfigError as error:
        raise ConfigError(f"configuration file {str(path)!r}: {error}") from error


#: The seeds the filters' and the simulated world's generators take: signed 64-bit integers.
SEED_RANGE = (-(2**63), 2**63 - 1)


def check_seed(seed: int) -> int:
    """``seed`` (a ``--seed`` flag's value) if the generators take it.

    >>> check_seed(2**64)
    Traceback (most recent call last):
    ...
    ValueError: --seed: expected an integer from -2**63 to 2**63 - 1, got 18446744073709551616

    Raises:
        ValueError: it is out of :data:`SEED_RANGE`.
    """
    if not SEED_RANGE[0] <= seed <= SEED_RANGE[1]:
        raise ValueError(f"--seed: expected an integer from -2**63 to 2**63 - 1, got {seed}")
    return seed


def build_system(settings: NeotaxisConfig, sensors: int, seed: int) -> Neotaxis:
    """The neotaxis system of the ``[system]`` settings for one robot with ``sensors`` sensors, filters
    drawn from ``seed``.

    Raises:
        ConfigError: the filters refuse a setting, or cannot be built at this size (``units = 10**12``).

    >>> build_system(NeotaxisConfig(network="kmeans"), 4, seed=0).sensors
    4
    >>> build_system(NeotaxisConfig(network="kmeans", units=10**12), 4, seed=0)  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    bridge.config.ConfigError: system: the filters cannot be built with these settings (...)
    """
    generator = torch.Generator().manual_seed(seed)
    try:
        return Neotaxis(1, sensors, settings, generator=generator)
    except ValueError as error:
        raise ConfigError(f"system: {error}") from error
    except RuntimeError as error:  # a size torch cannot allocate (units = 10**12)
        raise ConfigError(f"system: the filters cannot be built with these settings ({error})") from error


def with_overrides(config: Config, **overrides: Any) -> Config:
    """``config`` with the command line's values: ``port``, ``log``, ``checkpoint``, ``checkpoint_every``
    (``[daemon]``), ``network``, ``forgetting`` (``[system]``); ``None`` leaves a value as it is.

    >>> with_overrides(Config(), network="ng", forgetting=False, log=None).system.network
    'gas'
    """
    daemon_keys = {"port", "log", "checkpoint", "checkpoint_every"}
    system_keys = {"network", "forgetting"}
    unknown = set(overrides) - daemon_keys - system_keys
    if unknown:
        raise TypeError(f"with_overrides: unknown settings {sorted(unknown)}; valid: {sorted(daemon_keys | system_keys)}")
    given = {key: value for key, value in overrides.items() if value is not None}
    if "network" in given:
        given["network"] = network_name(given["network"])
    try:
        daemon = replace(config.daemon, **{k: v for k, v in given.items() if k in daemon_keys})
        system = replace(config.system, **{k: v for k, v in given.items() if k in system_keys})
    except ValueError as error:
        raise ConfigError(str(error)) from error
    return replace(config, daemon=daemon, system=system)
