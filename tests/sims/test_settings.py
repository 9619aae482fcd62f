"""The settings: every table, one validator naming the key, the doors' precedence, --set values as TOML."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated, Any, Literal, TypedDict

import pytest

from sims.settings import (
    Assignment,
    DaemonSettings,
    LinkSettings,
    NonEmpty,
    Range,
    Settings,
    SettingsError,
    assignment,
    check,
    parse_value,
    resolve,
    with_values,
)

FULL = """
[daemon]
port = "socket://127.0.0.1:5000"
baudrate = 19200
log = "run.jsonl"
checkpoint = "run.pt"
checkpoint_every = 5
seed = 3

[link]
handshake_timeout_s = 1.5
down_after_s = 2

[system]
network = "ng"
forgetting = false
threshold = 0.3
units = 8

[agent]
turn_rate_dps = 191.0
scan_on_novelty = true
"""


def parse(text: str) -> Settings:
    return resolve(Settings(), config_text=text).settings


def test_every_table_is_read_and_integers_become_floats() -> None:
    config = parse(FULL)
    assert config.daemon.port == "socket://127.0.0.1:5000"
    assert (config.daemon.baudrate, config.daemon.seed) == (19200, 3)
    assert config.daemon.checkpoint_every == 5.0 and isinstance(config.daemon.checkpoint_every, float)
    assert config.link.handshake_timeout_s == 1.5 and config.link.down_after_s == 2.0
    assert config.link.read_timeout_s == 0.02  # left out: default
    assert config.system.network == "gas"  # ng is the Neural Gas
    assert (config.system.forgetting, config.system.threshold, config.system.units) == (False, 0.3, 8)
    assert config.agent.turn_rate_dps == 191.0 and config.agent.scan_on_novelty


def test_empty_file_is_the_defaults() -> None:
    assert parse("") == Settings()
    assert Settings().system.network == "kmeans"


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("[daemon]\nbaudrate = 9600.5\n", "daemon.baudrate: expected an integer from 1200 to 4000000, got 9600.5 (float)"),
        ("[daemon]\nbaudrate = true\n", "daemon.baudrate: expected an integer from 1200 to 4000000, got True (bool)"),
        ("[daemon]\nbaudrate = 0\n", "daemon.baudrate: expected an integer from 1200 to 4000000, got 0 (below 1200 baud"),
        ("[daemon]\nseed = 100000000000000000000000\n", "daemon.seed: expected an integer from -2**63 to 2**63 - 1"),
        ("[system]\nforgetting = 1\n", "system.forgetting: expected a boolean, got 1 (int)"),
        ("[system]\nthreshold = false\n", "system.threshold: expected a number (float), got False (bool)"),
        ("[system]\nthreshold = inf\n", "system.threshold: expected a number (float), got inf (float)"),
        ("[system]\nrecovery_tau = \"none\"\n", "system.recovery_tau: expected a number (float), got 'none'"),
        ("[daemon]\nport = 5\n", "daemon.port: expected a string, got 5 (int)"),
        ("[agent]\nturn_speed = [1]\n", "agent.turn_speed: expected a number (float), got [1] (list)"),
        ("[daemon]\nspeed = 2\n", "daemon.speed: unknown key; valid keys: port, baudrate, log, checkpoint"),
        ("[robot]\nx = 1\n", "robot: unknown table; valid tables: daemon, link, system, agent"),
        ("daemon = 3\n", "daemon: expected a table ([daemon]), got 3"),
        ("[system]\nnetwork = \"hopfield\"\n", "system: unknown network 'hopfield'; valid networks: som"),
        ("[agent]\nsettle = -1\n", "agent: settle"),
        ("[agent]\nsettel = 1\n", "agent.settel: unknown key; valid keys: turn_rate_dps, turn_speed, settle,"),
        ("[link]\ndown_after_s = 0\n", "link.down_after_s: expected a number (float) in (0, 60], got 0 (a robot silent"),
        ("[link]\nstale_periods = 0.5\n", "link.stale_periods: expected a number (float) in (1, 1000], got 0.5 (a frame comes"),
        ("[daemon\n", "configuration file: not valid TOML"),
        ("a = " + "[" * 5000 + "]" * 5000 + "\n", "configuration file: not valid TOML"),
    ],
)
def test_bad_keys_and_values_are_errors_naming_the_key(text: str, message: str) -> None:
    with pytest.raises(SettingsError) as caught:
        parse(text)
    assert message in str(caught.value)


def test_a_file_is_named_in_its_errors(tmp_path: Path) -> None:
    path = tmp_path / "bad.toml"
    path.write_text("[agent]\nsettle = 'long'\n")
    with pytest.raises(SettingsError, match=r"^configuration file '.*bad.toml': agent.settle: expected a number"):
        resolve(Settings(), config=path)
    with pytest.raises(SettingsError, match="missing.toml': not found"):
        resolve(Settings(), config=tmp_path / "missing.toml")
    path.write_bytes(b"\xff\xfe[daemon]")
    with pytest.raises(SettingsError, match="cannot be read"):
        resolve(Settings(), config=path)
    good = tmp_path / "good.toml"
    good.write_text(FULL)
    assert resolve(Settings(), config=good).settings == parse(FULL)


def test_set_values_are_toml_values_or_bare_strings() -> None:
    assert parse_value("2") == 2 and parse_value("0.5") == 0.5 and parse_value("true") is True
    assert parse_value("[1, 2]") == [1, 2] and parse_value("{ a = 1 }") == {"a": 1}
    assert parse_value("socket://127.0.0.1:5000") == "socket://127.0.0.1:5000"  # not TOML: the text itself
    assert parse_value('"true"') == "true" and parse_value("") == ""
    assert assignment("  system.tau = 5 ") == Assignment("system.tau", 5, "  system.tau = 5 ")
    with pytest.raises(SettingsError, match=r"^--set: 'system.tau': expected KEY=VALUE"):
        assignment("system.tau")


@pytest.mark.parametrize(
    ("key", "value"),
    [("system.tau", "abc"), ("system.tau", "true"), ("agent.warmup", "nan"), ("daemon.baudrate", "1.5"),
     ("link.read_timeout_s", "inf"), ("system.confirm", '"6"')],
)
def test_the_file_and_set_refuse_a_value_with_one_message(key: str, value: str) -> None:
    table, name = key.split(".")
    with pytest.raises(SettingsError) as by_file:
        parse(f"[{table}]\n{name} = {value if value not in ('abc',) else repr(value)}\n")
    with pytest.raises(SettingsError) as by_set:
        resolve(Settings(), assignments=[assignment(f"{key}={value}")])
    assert by_file.value.where == "configuration file" and by_set.value.where == "--set"
    assert by_file.value.key == by_set.value.key == key
    assert by_file.value.problem == by_set.value.problem
    assert str(by_set.value) == f"--set: {key}: {by_set.value.problem}"


def test_doors_in_order_defaults_file_set_flags(tmp_path: Path) -> None:
    path = tmp_path / "run.toml"
    path.write_text('[system]\nnetwork = "som"\nthreshold = 0.3\n[agent]\nsettle = 1\n')
    flag = Assignment("system.network", "tkm", "system.network=tkm", "--network")
    resolved = resolve(
        Settings(),
        config=path,
        assignments=[assignment("system.threshold=0.2"), assignment("system.threshold=0.25"), flag],
    )
    config = resolved.settings
    assert (config.system.network, config.system.threshold, config.agent.settle) == ("tkm", 0.25, 1.0)
    assert config.system.tau is None and config.daemon == DaemonSettings()  # untouched: defaults
    assert dict(resolved.given) == {
        "system.network": "--network",
        "system.threshold": "--set",
        "agent.settle": f"configuration file {str(path)!r}",
    }


def test_values_are_checked_together_once_whatever_their_order() -> None:
    paper = Settings(system=Settings().system.paper())  # confirm = span = 1
    both = [assignment("system.confirm=6"), assignment("system.span=16")]
    assert resolve(paper, assignments=both).settings.system.confirm == 6  # not refused half way
    with pytest.raises(SettingsError, match=r"^--set: system: need 1 <= confirm <= span cycles, got confirm=6, span=1$"):
        resolve(paper, assignments=both[:1])


def test_scenario_keys_are_handed_back_and_other_tables_refused() -> None:
    given = [assignment("world.noise_lsb=2"), assignment("system.tau=5")]
    resolved = resolve(Settings(), assignments=given, scenario_tables=["world", "timing"])
    assert resolved.scenario == (given[0],) and resolved.settings.system.tau == 5.0
    with pytest.raises(SettingsError, match=r"^--set: world.noise_lsb: unknown table 'world'; valid tables: daemon, link, system, agent$"):
        resolve(Settings(), assignments=given)


def test_the_python_door_checks_the_same() -> None:
    assert with_values(Settings(), {"daemon.port": "/dev/ttyUSB0", "system.network": "som"}).daemon.port == "/dev/ttyUSB0"
    with pytest.raises(SettingsError, match=r"^daemon.checkpoint_every: expected a number \(float\) > 0, got 0.0$"):
        with_values(Settings(), {"daemon.checkpoint_every": 0.0})
    with pytest.raises(SettingsError, match=r"^checkpoint_every: expected a number \(float\) > 0, got 0$"):
        DaemonSettings(checkpoint_every=0)
    assert LinkSettings(down_after_s=2).down_after_s == 2.0  # made a float where it is made


@pytest.mark.parametrize(
    "key", ["agent.warmup", "agent.settle", "agent.scan_pause", "system.resolution", "system.vigilance", "link.down_after_s"]
)
def test_nan_is_refused_for_every_number(key: str) -> None:
    # NaN passes every range check written as "not below the lower bound"; a NaN warm-up made the
    # agent's wheel speeds NaN, and the daemon died at its first command to the robot
    table, name = key.split(".")
    with pytest.raises(SettingsError, match=rf"^configuration file: {table}\.{name}: expected a number \(float\)"):
        parse(f"[{table}]\n{name} = nan\n")


class Inner(TypedDict):
    on: Literal["turn", "none"]
    off: Literal["turn", "none"]


class Outer(TypedDict, total=False):
    span: Annotated[list[Annotated[float, Range(0)]], NonEmpty()]
    expected: Literal["turn", "none"] | Inner
    where: float | dict[str, float]


@pytest.mark.parametrize(
    ("value", "message"),
    [
        ({"span": []}, "t.span: expected a list of at least one item, got []"),
        ({"span": [1, -1]}, "t.span.1: expected a number (float) >= 0, got -1"),
        ({"expected": "maybe"}, "t.expected: expected one of 'turn', 'none' or a table of on, off, got 'maybe' (str)"),
        ({"expected": {"on": "turn", "off": 3}}, "t.expected.off: expected one of 'turn', 'none', got 3 (int)"),
        ({"expected": {"on": "turn"}}, "t.expected.off: missing key; t.expected needs on, off"),
        ({"where": {"a": "x"}}, "t.where.a: expected a number (float), got 'x' (str)"),
        ({"other": 1}, "t.other: unknown key; valid keys: span, expected, where"),
    ],
)
def test_the_validator_walks_tables_lists_and_unions(value: dict[str, Any], message: str) -> None:
    with pytest.raises(SettingsError) as caught:
        check("t", value, Outer)
    assert str(caught.value) == message
    assert check("t", {"span": [0, 2], "expected": {"on": "turn", "off": "none"}, "where": 3}, Outer) == {
        "span": [0.0, 2.0],
        "expected": {"on": "turn", "off": "none"},
        "where": 3.0,
    }
