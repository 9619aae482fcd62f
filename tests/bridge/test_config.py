"""The daemon's configuration file: every table, type checks naming the key, and the command line's overrides."""

from __future__ import annotations

from pathlib import Path

import pytest

from bridge.config import Config, ConfigError, load_config, parse_config, with_overrides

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


def test_every_table_is_read_and_integers_become_floats() -> None:
    config = parse_config(FULL)
    assert config.daemon.port == "socket://127.0.0.1:5000"
    assert (config.daemon.baudrate, config.daemon.seed) == (19200, 3)
    assert config.daemon.checkpoint_every == 5.0 and isinstance(config.daemon.checkpoint_every, float)
    assert config.link.handshake_timeout_s == 1.5 and config.link.down_after_s == 2.0
    assert config.link.read_timeout_s == 0.02  # left out: default
    assert config.system.network == "gas"  # ng is the Neural Gas
    assert (config.system.forgetting, config.system.threshold, config.system.units) == (False, 0.3, 8)
    assert config.agent.turn_rate_dps == 191.0 and config.agent.scan_on_novelty


def test_empty_file_is_the_defaults() -> None:
    assert parse_config("") == Config()
    assert Config().system.network == "kmeans"


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("[daemon]\nbaudrate = 9600.5\n", "daemon.baudrate: expected an integer, got 9600.5 (float)"),
        ("[daemon]\nbaudrate = true\n", "daemon.baudrate: expected an integer, got True (bool)"),
        ("[system]\nforgetting = 1\n", "system.forgetting: expected a boolean, got 1 (int)"),
        ("[system]\nthreshold = false\n", "system.threshold: expected a number (float), got False (bool)"),
        ("[system]\nrecovery_tau = \"none\"\n", "system.recovery_tau: expected a number (float), got 'none'"),
        ("[daemon]\nport = 5\n", "daemon.port: expected a string, got 5 (int)"),
        ("[agent]\nturn_speed = [1]\n", "agent.turn_speed: expected a number (float), got [1] (list)"),
        ("[daemon]\nspeed = 2\n", "daemon.speed: unknown key; valid keys: port, baudrate, log, checkpoint"),
        ("[robot]\nx = 1\n", "robot: unknown table; valid tables: daemon, link, system, agent"),
        ("daemon = 3\n", "daemon: expected a table ([daemon]), got 3"),
        ("[system]\nnetwork = \"hopfield\"\n", "system: unknown network 'hopfield'; valid networks: som"),
        ("[agent]\nsettle = -1\n", "agent: settle"),
        ("[agent]\nsettel = 1\n", "agent.settel: unknown key; valid keys: turn_rate_dps, turn_speed, settle,"),
        ("[link]\ndown_after_s = 0\n", "link: down_after_s must be > 0, got 0.0"),
        ("[link]\nstale_periods = 0.5\n", "link: stale_periods must be > 1 (a frame comes once a sample period"),
        ("[daemon\n", "<config>: not valid TOML"),
    ],
)
def test_bad_keys_and_values_are_errors_naming_the_key(text: str, message: str) -> None:
    with pytest.raises(ConfigError) as caught:
        parse_config(text)
    assert message in str(caught.value)


def test_load_config_names_the_file(tmp_path: Path) -> None:
    path = tmp_path / "bad.toml"
    path.write_text("[agent]\nsettle = 'long'\n")
    with pytest.raises(ConfigError, match=r"bad.toml.*agent.settle: expected a number"):
        load_config(path)
    with pytest.raises(ConfigError, match="cannot be read"):
        load_config(tmp_path / "missing.toml")
    path.write_bytes(b"\xff\xfe[daemon]")
    with pytest.raises(ConfigError, match="cannot be read"):
        load_config(path)
    good = tmp_path / "good.toml"
    good.write_text(FULL)
    assert load_config(good) == parse_config(FULL)


def test_flags_override_the_file_and_none_leaves_it() -> None:
    config = parse_config(FULL)
    changed = with_overrides(config, port="/dev/ttyUSB0", network="som", forgetting=True, log=None, checkpoint=None)
    assert changed.daemon.port == "/dev/ttyUSB0"
    assert changed.daemon.log == "run.jsonl" and changed.daemon.checkpoint == "run.pt"
    assert (changed.system.network, changed.system.forgetting) == ("som", True)
    assert changed.system.threshold == 0.3 and changed.agent == config.agent
    with pytest.raises(ConfigError, match="checkpoint_every must be > 0"):
        with_overrides(config, checkpoint_every=0.0)
    with pytest.raises(TypeError, match="unknown settings"):
        with_overrides(config, speed=2)


@pytest.mark.parametrize(
    "key", ["agent.warmup", "agent.settle", "agent.scan_pause", "system.resolution", "system.vigilance", "link.down_after_s"]
)
def test_nan_is_refused_for_every_number(key: str) -> None:
    # NaN passes every range check written as "not below the lower bound"; a NaN warm-up made the
    # agent's wheel speeds NaN, and the daemon died at its first command to the robot
    table, name = key.split(".")
    with pytest.raises(ConfigError, match=rf"^{table}\.{name}: expected a number \(float\), got nan \(float\)$"):
        parse_config(f"[{table}]\n{name} = nan\n")
