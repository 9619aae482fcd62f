"""``neotaxis demo``: Experiment 1 of the paper's Table 1, end to end through the serial path, with no hardware.

::

    neotaxis demo [--json] [--speed N] [--network som|tkm|kmeans|ng] [--forgetting on|off]
                  [--scenario FILE] [--seed N] [--hc11] [--throttle N]

``--throttle N`` slows the emulated robot on purpose (``neotaxis emulate --throttle``: a busy machine).
With ``--hc11`` the robot is the 68HC11 firmware on the emulated board (``neotaxis emulate --hc11``)
at ``--speed`` :data:`HC11_SPEED` by default, and stderr also gets the line
``firmware sha256=<hex> instructions=<n> cycles=<n>``: the SHA-256 of the image's data bytes in address
order, and the instructions and E-clock cycles the emulated chip executed.

1. Starts the emulated robot as a process of its own (``neotaxis emulate --pty --record ...``) in
   Experiment 1's light world, robot time running ``--speed`` times the wall clock (default
   :data:`DEFAULT_SPEED`: the 43 s of the experiment take about 22 s, the whole demo about 30 s).
   Faster clocks work too, but the host's delays grow with them in robot time: a wheel command
   that leaves late makes an open-loop turn long or short, so on a busy machine turns land less
   well above about 4.
2. Runs the daemon's loop (:class:`bridge.daemon.Daemon`) against it through the real serial path
   (a pseudo-terminal, protocol v1 at 9600 baud in robot time) until the experiment's end. The
   agent's turning rate is the emulated robot's (from the scenario's wheel base and top speed).
3. Scores each stage with the experiments' rule (:func:`sims.experiments.scoring.observe`) from the
   EMULATOR's recorded true heading, not from what the daemon believes: the stage's first
   comparator-driven turn that starts within ``timing.window`` of its event is a ``turn`` if it ends
   within ``timing.tolerance_deg`` of the light switched at that event, ``other`` if it ends anywhere
   else, and without one the stage is ``none``.

The lights' timing: the lead-in is moved half a sample period off the robot's sampling grid
(:func:`demo_scenario`), so that no flash edge coincides with a sample.

The lights' layout. The emulated world keeps each light where the scenario puts it (it does not move
lights with the robot, as the simulator's Table 1 runs do), so the demo lays Experiment 1 out as a
lab would: each light switched on stands ``relative_deg`` further round from the light before it
(the first from the robot's starting heading). With the shipped scenario that is A at 90 degrees, B at
180 and C at 270: a robot that faced each light in turn meets the next one on its left sensor, as in
the paper. Light bearings for scoring are taken from the origin (turns are made in place).

Output: a table on stderr, one row per stage (expected action, observed action, heading change,
frames received) and a summary line; with ``--json`` stdout holds only JSON: a list, one object per
stage, with ``stage``, ``name``, ``expected`` (``"turn"`` or ``"none"``), ``observed`` (``"turn"``,
``"none"`` or ``"other"``), ``heading_change_deg`` (the signed change of true heading over the
stage's first comparator-driven turn, in ``(-180, 180]``, ``null`` if none) and ``frames_received``
(sensor frames the daemon decoded from the stage's event to the next). Exit status 0 once the run
is complete (whatever it observed), 1 if the emulated robot could not be started or reached, 2 for
bad arguments.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import re
import select
import subprocess
import sys
import tempfile
import time
from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import IO, Any, TextIO

__all__ = [
    "DEFAULT_SPEED",
    "StageResult",
    "configure",
    "demo_scenario",
    "run",
    "run_demo",
    "scenario_number",
    "score",
    "to_toml",
    "wrap_deg",
]

#: Robot seconds per wall-clock second by default: Experiment 1's 43 s take about 22 s.
DEFAULT_SPEED = 2.0
#: Robot seconds per wall-clock second with ``--hc11``: the emulated chip runs about 1.5 times real time.
HC11_SPEED = 1.0
#: How long the emulated robot may take to start and print its port.
START_TIMEOUT_S = 60.0
_BARE_KEY = re.compile(r"^[A-Za-z0-9_-]+$")


@dataclass(frozen=True)
class StageResult:
    """One stage of the demo, as printed (the JSON object's fields)."""

    stage: int
    name: str
    expected: str
    observed: str
    heading_change_deg: float | None
    frames_received: int


def wrap_deg(angle: float) -> float:
    """``angle`` degrees wrapped into ``(-180, 180]``.

    >>> wrap_deg(270.0), wrap_deg(-180.0), wrap_deg(45.5)
    (-90.0, 180.0, 45.5)
    """
    wrapped = math.remainder(angle, 360.0)
    return 180.0 if wrapped == -180.0 else wrapped


def _toml_value(value: Any) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int | float):
        if not math.isfinite(value):
            raise ValueError(f"to_toml: cannot write {value!r}")
        return repr(value)
    if isinstance(value, str):
        return json.dumps(value)
    if isinstance(value, list):
        return "[" + ", ".join(_toml_value(item) for item in value) + "]"
    if isinstance(value, dict):
        return "{ " + ", ".join(f"{_toml_key(k)} = {_toml_value(v)}" for k, v in value.items()) + " }"
    raise ValueError(f"to_toml: cannot write a {type(value).__name__}")


def _toml_key(key: str) -> str:
    return key if _BARE_KEY.match(key) else json.dumps(key)


def to_toml(data: dict[str, Any]) -> str:
    """A TOML document for ``data``: tables of values, arrays of tables, nested values inline.

    >>> import tomllib
    >>> data = {"world": {"noise_lsb": 1.0, "name": "lab"}, "experiment": [{"number": 1, "stages": [{"a": 2}]}]}
    >>> text = to_toml(data)
    >>> print(text)
    [world]
    noise_lsb = 1.0
    name = "lab"
    <BLANKLINE>
    [[experiment]]
    number = 1
    stages = [{ a = 2 }]
    <BLANKLINE>
    >>> tomllib.loads(text) == data
    True
    """
    blocks = []
    for name, value in data.items():
        if isinstance(value, dict):
            tables = [(f"[{_toml_key(name)}]", value)]
        elif isinstance(value, list) and value and all(isinstance(v, dict) for v in value):
            tables = [(f"[[{_toml_key(name)}]]", v) for v in value]
        else:
            raise ValueError(f"to_toml: top-level {name!r} must be a table or an array of tables")
        for header, table in tables:
            lines = [header] + [f"{_toml_key(k)} = {_toml_value(v)}" for k, v in table.items()]
            blocks.append("\n".join(lines) + "\n")
    return "\n".join(blocks)


def scenario_number(table: dict[str, Any], name: str, key: str) -> float:
    """The number at ``key`` of the scenario's table ``[name]``, or a ValueError naming both.

    >>> scenario_number({"window": "4 s"}, "timing", "window")
    Traceback (most recent call last):
    ...
    ValueError: scenario [timing] window: expected a finite number, got '4 s'
    """
    value = table.get(key)
    if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value):
        raise ValueError(f"scenario [{name}] {key}: expected a finite number, got {value!r}")
    return float(value)


def demo_scenario(data: dict[str, Any], experiment: int = 1) -> dict[str, Any]:
    """The scenario data with ``experiment`` only and its lights laid out as the demo's world holds them.

    Each light switched on stands ``relative_deg`` further round from the light switched on before
    it (the first from the starting heading); see the module docstring. The lead-in is moved to half
    a sample period after a sampling instant (3.0 s becomes 3.025 s at 20 Hz), so that the lights'
    switch-ons and flash edges fall between the robot's samples, never on them: a flash edge at a
    sampling instant is decided by rounding (see :mod:`sims.lights`), and the emulated robot's clock
    rounds differently from sample to sample, which would make a regular flash look irregular.

    >>> stages = [{"light": "A", "relative_deg": 90.0}, {"light": "B", "relative_deg": 90.0},
    ...           {"light": "A", "switch": "off"}]
    >>> data = {"world": {"sample_period": 0.05}, "timing": {"lead_in": 3.0}, "experiment": [{"number": 1, "stages": stages}]}
    >>> out = demo_scenario(data)
    >>> [stage.get("relative_deg") for stage in out["experiment"][0]["stages"]], out["timing"]["lead_in"]
    ([90.0, 180.0, None], 3.025)

    Raises:
        ValueError: the scenario has no such experiment, or a light's ``relative_deg`` is not one number.
    """
    chosen = [e for e in data.get("experiment", []) if e.get("number") == experiment]
    if not chosen:
        numbers = [e.get("number") for e in data.get("experiment", [])]
        raise ValueError(f"the scenario has no experiment {experiment}; it has {numbers}")
    stages = []
    bearing = 0.0
    for k, stage in enumerate(chosen[0]["stages"]):
        stage = dict(stage)
        if stage.get("switch", "on") == "on":
            relative = stage.get("relative_deg")
            if isinstance(relative, bool) or not isinstance(relative, int | float):
                raise ValueError(
                    f"experiment {experiment} stage {k + 1}: the demo needs relative_deg as one number, got {relative!r}"
                )
            bearing = wrap_deg(bearing + float(relative))
            stage["relative_deg"] = bearing
        stages.append(stage)
    timing = dict(data.get("timing", {}))
    world = data.get("world", {})
    period = scenario_number(world, "world", "sample_period") if "sample_period" in world else 0.0
    if period > 0 and "lead_in" in timing:
        lead_in = scenario_number(timing, "timing", "lead_in")
        timing["lead_in"] = round((math.floor(lead_in / period + 1e-9) + 0.5) * period, 9)
    rest = {k: v for k, v in data.items() if k not in ("experiment", "timing")}
    return {**rest, "timing": timing, "experiment": [{**chosen[0], "stages": stages}]}


def settled_headings(records: Sequence[dict[str, Any]]) -> dict[int, float]:
    """Robot ms of each recorded frame -> the true heading at the first recorded frame at or after it
    with both wheels stopped (the heading the robot comes to rest at); frames after the last stop are left out.

    >>> rows = [{"t": 0.0, "heading_deg": 0.0, "wheels": [0, 0]}, {"t": 0.05, "heading_deg": 5.0, "wheels": [-1, 1]},
    ...         {"t": 0.1, "heading_deg": 9.0, "wheels": [0, 0]}, {"t": 0.15, "heading_deg": 9.0, "wheels": [-1, 1]}]
    >>> settled_headings(rows)
    {100: 9.0, 50: 9.0, 0: 0.0}
    """
    settled: dict[int, float] = {}
    rest: float | None = None
    for record in reversed(records):
        if not any(record["wheels"]):
            rest = float(record["heading_deg"])
        if rest is not None:
            settled[round(float(record["t"]) * 1000)] = rest
    return settled


def score(
    stages: Sequence[Any],
    light_bearings_deg: Sequence[float],
    frames: Sequence[tuple[int, bool, bool]],
    headings: dict[int, float],
    *,
    forgetting: bool,
    window: float,
    tolerance_deg: float,
    end_ms: int,
) -> list[StageResult]:
    """Score every stage from the daemon's turns and the emulator's true headings.

    Args:
        stages: the variant's :class:`~sims.experiments.scenario.Stage` s.
        light_bearings_deg: each light's bearing from the origin, degrees.
        frames: per frame the daemon handled, in order: ``(robot_ms, turn started, turn done)``.
        headings: robot ms -> the true heading (degrees) the robot comes to rest at, from the emulator's
            record (:func:`settled_headings`): a turn ends where the robot stopped, which is a
            command's latency after the frame at which the agent stopped it.
        forgetting: which of a stage's expectations applies.
        window, tolerance_deg: the scoring rule's (``[timing]``).
        end_ms: robot time of the experiment's end (the last stage's frames count up to it).

    A frame with no recorded heading (it never came from the emulator) cannot have been the start
    or end of a turn the emulator made, and is left out of the turns.
    """
    import torch

    from sims.experiments.scoring import observe, turns_of

    known = [f for f in frames if f[0] in headings]
    time_s = torch.tensor([[ms / 1000] for ms, _, _ in known], dtype=torch.float64).reshape(-1, 1)
    started = torch.tensor([[s] for _, s, _ in known], dtype=torch.bool).reshape(-1, 1)
    done = torch.tensor([[d] for _, _, d in known], dtype=torch.bool).reshape(-1, 1)
    heading = torch.tensor([headings[ms] for ms, _, _ in known], dtype=torch.float64)
    bearings = torch.tensor(list(light_bearings_deg), dtype=torch.float64)
    offsets = torch.deg2rad((bearings[None, :] - heading[:, None] + 180.0) % 360.0 - 180.0).unsqueeze(1)
    turns = turns_of(time_s, started, done, offsets)[0] if known else []
    heading_at = {round(ms / 1000, 6): headings[ms] for ms, _, _ in known}
    results = []
    for k, stage in enumerate(stages):
        stop_s = stages[k + 1].time if k + 1 < len(stages) else end_ms / 1000
        observed = observe(turns, event=stage.time, window=window, light=stage.light, tolerance_deg=tolerance_deg)
        first = next((t for t in sorted(turns, key=lambda t: t.start) if stage.time <= t.start < stage.time + window), None)
        change = None
        if first is not None:
            change = round(wrap_deg(heading_at[round(first.end, 6)] - heading_at[round(first.start, 6)]), 2)
        received = sum(1 for ms, _, _ in frames if stage.time <= ms / 1000 < stop_s)
        expected = stage.expected["on" if forgetting else "off"]
        results.append(StageResult(stage.number, stage.name, expected, observed, change, received))
    return results


def configure(parser: argparse.ArgumentParser) -> None:
    """Add the flags of ``neotaxis demo``."""
    from bridge.config import DEFAULT_NETWORK
    from bridge.daemon import add_agent_flags

    add_agent_flags(parser, default_network=DEFAULT_NETWORK)
    parser.add_argument("--json", action="store_true", help="print only JSON on stdout (the table goes to stderr)")
    parser.add_argument(
        "--speed",
        type=float,
        default=None,
        help=f"robot seconds per wall-clock second (default {DEFAULT_SPEED:g}; {HC11_SPEED:g} with --hc11)",
    )
    parser.add_argument("--scenario", type=Path, metavar="FILE", help="scenario TOML (default: sims/scenarios/table1.toml)")
    parser.add_argument("--seed", type=int, default=0, help="seeds the emulated world's noise and the filters (0)")
    parser.add_argument("--log", type=Path, metavar="FILE.jsonl", help="also keep the daemon's telemetry")
    parser.add_argument("--record", type=Path, metavar="FILE.jsonl", help="also keep the emulator's ground truth")
    parser.add_argument(
        "--hc11", action="store_true", help="the robot is the 68HC11 firmware on the emulated board (emulate --hc11)"
    )
    parser.add_argument(
        "--throttle", type=float, metavar="N", help="slow the emulated robot on purpose (emulate --throttle N)"
    )


def _first_line(process: subprocess.Popen[str], timeout_s: float, errors: Path) -> str:
    """The port the emulator printed; if it printed none, why (the last line of its stderr, in ``errors``)."""
    if process.stdout is None:
        raise RuntimeError("the emulator's stdout is not a pipe")
    ready, _, _ = select.select([process.stdout], [], [], timeout_s)
    line = process.stdout.readline().strip() if ready else ""
    if line:
        return line
    if not ready:
        raise RuntimeError(f"the emulated robot printed no port within {timeout_s:g} s")
    try:
        status = process.wait(10)  # its stdout ended: it is exiting
    except subprocess.TimeoutExpired:
        status = None
    said = errors.read_text(encoding="utf-8", errors="replace").strip().splitlines()
    raise RuntimeError(
        f"the emulated robot exited (status {status}) without printing its port: {said[-1] if said else 'it said nothing'}"
    )


def _stop(process: subprocess.Popen[str]) -> None:
    if process.poll() is None:
        process.terminate()
    try:
        process.wait(10)
    except subprocess.TimeoutExpired:
        process.kill()
        process.wait()


def run_demo(
    *,
    network: str,
    forgetting: bool,
    speed: float,
    seed: int,
    scenario: Path | None,
    progress: IO[str],
    log: Path | None = None,
    record: Path | None = None,
    hc11: bool = False,
    throttle: float | None = None,
) -> list[StageResult]:
    """Run the demo (see the module docstring) and return its stages; ``progress`` gets what happens."""
    from dataclasses import replace

    from bridge.config import Config, with_overrides
    from bridge.daemon import Daemon, build_agent, open_robot
    from bridge.telemetry import TelemetryLog, read_records
    from sims.drive import DifferentialDrive
    from sims.experiments.scenario import Scenario, load_scenario

    loaded = load_scenario(scenario)
    data = demo_scenario(loaded.data)
    layout = Scenario(data, loaded.source)
    variant = layout.variants()[0]
    world, timing = layout.world, layout.timing
    drive = DifferentialDrive(
        wheel_base=scenario_number(world, "world", "wheel_base"), max_speed=scenario_number(world, "world", "max_speed")
    )
    window = scenario_number(timing, "timing", "window")  # read now: a bad one is refused before the run
    tolerance_deg = scenario_number(timing, "timing", "tolerance_deg")
    config = with_overrides(Config(), network=network, forgetting=forgetting)
    config = replace(
        config,
        daemon=replace(config.daemon, seed=seed),
        agent=replace(config.agent, turn_rate_dps=math.degrees(drive.nominal_turn_rate) * config.agent.turn_speed),
    )
    frames: list[tuple[int, bool, bool]] = []
    with tempfile.TemporaryDirectory(prefix="neotaxis-demo-") as folder:
        scenario_file = Path(folder) / "experiment1.toml"
        scenario_file.write_text(to_toml(data), encoding="utf-8")
        record = record or Path(folder) / "emulator.jsonl"
        command = [
            sys.executable, "-m", "bridge", "emulate", "--pty", "--scenario", str(scenario_file),
            "--record", str(record), "--speed", f"{speed:g}", "--seed", str(seed),
        ] + (["--hc11"] if hc11 else []) + ([f"--throttle={throttle:g}"] if throttle is not None else [])  # fmt: skip
        root = str(Path(__file__).resolve().parent.parent)
        env = {**os.environ, "PYTHONPATH": os.pathsep.join(filter(None, [root, os.environ.get("PYTHONPATH")]))}
        print(f"neotaxis demo: starting the emulated robot ({' '.join(command[1:])})", file=progress)
        errors_file = Path(folder) / "emulator.stderr"
        with errors_file.open("w") as errors, _maybe_open(log) as log_file:
            process = subprocess.Popen(command, stdout=subprocess.PIPE, stderr=errors, text=True, env=env)
            try:
                port = _first_line(process, START_TIMEOUT_S, errors_file)
                config = with_overrides(config, port=port)
                robot = open_robot(config)
                print(
                    f"neotaxis demo: robot on {port}; network {config.system.network}, forgetting "
                    f"{'on' if forgetting else 'off'}; Experiment 1 takes {variant.end:g} s of robot time",
                    file=progress,
                )
                agent = build_agent(config, robot.sensors, robot.sensor_bearings)
                daemon = Daemon(
                    robot,
                    agent,
                    TelemetryLog(log_file),
                    on_step=lambda sample, step: frames.append(
                        (sample.robot_ms, bool(step.turn[0] != 0), bool(step.turn_done[0]))
                    ),
                )
                start = time.monotonic()
                try:
                    daemon.run(until_robot_ms=round(variant.end * 1000))
                finally:
                    daemon.close()
                print(
                    f"neotaxis demo: {daemon.frames_handled} frames in {time.monotonic() - start:.1f} s, "
                    f"{daemon.decisions} decisions; link counters {_drops(daemon.counters())}",
                    file=progress,
                )
            finally:
                _stop(process)
        headings = settled_headings(list(read_records(record)))
        if hc11:
            print(firmware_report(errors_file.read_text(encoding="utf-8")), file=progress)
    bearings = [float(light.bearing_deg or 0.0) for light in variant.lights]
    return score(
        variant.stages,
        bearings,
        frames,
        headings,
        forgetting=forgetting,
        window=window,
        tolerance_deg=tolerance_deg,
        end_ms=round(variant.end * 1000),
    )


@contextmanager
def _maybe_open(path: Path | None) -> Iterator[TextIO | None]:
    if path is None:
        yield None
        return
    with path.open("w", encoding="utf-8") as handle:
        yield handle


def firmware_report(emulator_stderr: str) -> str:
    """The ``firmware sha256=<hex> instructions=<n> cycles=<n>`` line (and the headroom) from ``emulate --hc11``.

    >>> text = "neotaxis emulate: firmware sha256=" + "ab" * 32 + " instructions=5 cycles=9 headroom=1.50"
    >>> print(firmware_report(text))  # doctest: +ELLIPSIS
    firmware sha256=abab...ab instructions=5 cycles=9
    neotaxis demo: the emulated 68HC11 ran 1.50 times faster than real time
    """
    found = re.search(r"(firmware sha256=[0-9a-f]{64} instructions=\d+ cycles=\d+) headroom=([0-9.]+|inf)", emulator_stderr)
    if found is None:
        raise RuntimeError("the emulated 68HC11 did not report its firmware line (emulate --hc11 stderr)")
    return f"{found.group(1)}\nneotaxis demo: the emulated 68HC11 ran {found.group(2)} times faster than real time"


def _drops(counters: dict[str, int]) -> str:
    keys = ("crc_errors", "framing_errors", "oversize", "unknown_type", "seq_gaps", "reconnects")
    return ", ".join(f"{key} {counters[key]}" for key in keys)


def table(results: Sequence[StageResult]) -> str:
    """The human-readable table of the stages, with a summary line."""
    lines = [f"{'stage':<24} {'paper':<6} {'robot':<6} {'heading change':>14} {'frames':>7}"]
    for r in results:
        change = "-" if r.heading_change_deg is None else f"{r.heading_change_deg:+.1f} deg"
        mark = "" if r.observed == r.expected else "   <- differs from the paper"
        lines.append(
            f"{f'{r.stage} {r.name}':<24} {r.expected:<6} {r.observed:<6} {change:>14} {r.frames_received:>7}{mark}"
        )
    matched = sum(r.observed == r.expected for r in results)
    lines.append(f"{matched} of {len(results)} stages as in the paper's Table 1 (Experiment 1)")
    return "\n".join(lines)


def run(args: argparse.Namespace) -> int:
    """Run the demo and print its stages."""
    from bridge.config import check_seed, network_name
    from bridge.daemon import check_distinct_files, check_in_a_folder
    from bridge.emulator.emulator import check_speed, check_throttle
    from bridge.serial_port import Disconnected

    if args.speed is None:
        args.speed = HC11_SPEED if args.hc11 else DEFAULT_SPEED
    try:
        check_speed(args.speed)
        check_throttle(args.throttle)
        check_seed(args.seed)
        check_distinct_files(log=args.log, record=args.record, scenario=args.scenario)
        check_in_a_folder("--log", args.log)  # found before the run, not after it
        check_in_a_folder("--record", args.record)
    except ValueError as error:
        print(f"neotaxis demo: {error}", file=sys.stderr)
        return 2
    forgetting = args.forgetting != "off"
    try:
        results = run_demo(
            network=network_name(args.network),
            forgetting=forgetting,
            speed=args.speed,
            seed=args.seed,
            scenario=args.scenario,
            progress=sys.stderr,
            log=args.log,
            record=args.record,
            hc11=args.hc11,
            throttle=args.throttle,
        )
    except ValueError as error:
        print(f"neotaxis demo: {error}", file=sys.stderr)
        return 2
    except (RuntimeError, Disconnected, OSError) as error:
        print(f"neotaxis demo: {error}", file=sys.stderr)
        return 1
    print(table(results), file=sys.stderr)
    if args.json:
        print(json.dumps([r.__dict__ for r in results], indent=None))
    return 0
