"""One settings path: a bad value is refused with the same message by every command that runs the system
(``experiment``, ``run``, ``demo``, ``replay``), whether it came by ``--set`` or by ``--config``.

Every case is refused before anything runs (no simulation, no emulator, no port opened).
"""

from __future__ import annotations

from pathlib import Path

import pytest

from bridge.cli import main

COMMANDS = {
    "experiment": ["experiment", "table1"],
    "run": ["run", "--port", "loop://"],
    "demo": ["demo"],
    "replay": ["replay", "frames.jsonl"],
}
#: --set value -> the message, from the key on (the same on every door)
BAD = {
    "system.tau=abc": "system.tau: expected a number (float), got 'abc' (str)",
    "system.tau=true": "system.tau: expected a number (float), got True (bool)",
    "agent.warmup=nan": "agent.warmup: expected a number (float), got nan (float)",
    "daemon.baudrate=0": "daemon.baudrate: expected an integer from 1200 to 4000000, got 0 (below 1200 baud",
    "link.read_timeout_s=inf": "link.read_timeout_s: expected a number (float) in (0, 1], got inf (float)",
    "system.tua=1": "system.tua: unknown key; valid keys: network, tuned_network, units, lag, tau, alpha,",
}


def refusal(capsys: pytest.CaptureFixture[str], argv: list[str]) -> str:
    """What the command said on stderr when it refused ``argv`` (exit 2, nothing on stdout, no traceback)."""
    assert main(argv) == 2
    out = capsys.readouterr()
    assert out.out == "" and "Traceback" not in out.err and "starting" not in out.err
    return out.err


@pytest.mark.parametrize("value", BAD)
def test_a_bad_set_value_gets_the_same_error_naming_the_key_from_every_command(
    value: str, capsys: pytest.CaptureFixture[str]
) -> None:
    said = {name: refusal(capsys, [*argv, "--set", value]) for name, argv in COMMANDS.items()}
    for name, err in said.items():
        assert err.startswith(f"neotaxis {name}: --set: {BAD[value]}"), err
    assert len({err.partition(": ")[2] for err in said.values()}) == 1  # word for word, after the command's name


@pytest.mark.parametrize("value", BAD)
def test_the_same_value_in_the_configuration_file_gets_the_same_error(
    value: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    key, _, text = value.partition("=")
    table, name = key.split(".")
    config = tmp_path / "settings.toml"
    config.write_text(f"[{table}]\n{name} = {repr(text) if text == 'abc' else text}\n")
    by_set = refusal(capsys, [*COMMANDS["run"], "--set", value]).partition("--set: ")[2]
    for command, argv in COMMANDS.items():
        err = refusal(capsys, [*argv, "--config", str(config)])
        assert err == f"neotaxis {command}: configuration file {str(config)!r}: {by_set}"


def test_values_the_settings_refuse_together_are_named_by_table_on_every_command(
    capsys: pytest.CaptureFixture[str],
) -> None:
    for name, argv in COMMANDS.items():
        err = refusal(capsys, [*argv, "--set", "agent.settle=-1"])
        assert err == f"neotaxis {name}: --set: agent: settle: expected a finite number >= 0, got -1.0\n"


def test_a_flag_is_a_key_and_goes_through_the_same_check(capsys: pytest.CaptureFixture[str]) -> None:
    err = refusal(capsys, [*COMMANDS["run"], "--checkpoint-every", "0"])
    assert err == "neotaxis run: --checkpoint-every: daemon.checkpoint_every: expected a number (float) > 0, got 0.0\n"
    for name in ("replay", "demo"):
        err = refusal(capsys, [*COMMANDS[name], "--seed", str(2**63)])
        assert err == f"neotaxis {name}: --seed: daemon.seed: expected an integer from -2**63 to 2**63 - 1, got {2**63}\n"
    assert refusal(capsys, [*COMMANDS["run"], "--set", "system.tau=abc", "--network", "ng"]).startswith(
        "neotaxis run: --set: system.tau"  # every door is read before any is used
    )


def test_scenario_keys_go_to_the_commands_with_a_scenario_and_are_refused_by_the_others(
    capsys: pytest.CaptureFixture[str],
) -> None:
    message = "--set: timing.stage: expected a number (float) in (0, 3600], got 'abc' (str)"
    for name in ("experiment", "demo"):
        assert refusal(capsys, [*COMMANDS[name], "--set", "timing.stage=abc"]) == f"neotaxis {name}: {message}\n"
    for name in ("run", "replay"):
        err = refusal(capsys, [*COMMANDS[name], "--set", "world.noise_lsb=2"])
        assert err == (
            f"neotaxis {name}: --set: world.noise_lsb: unknown table 'world'; valid tables: daemon, link, system, agent\n"
        )
