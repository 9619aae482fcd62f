"""``neotaxis run``: the bridge daemon, the neotaxis agent driving a robot on a serial line.

::

    neotaxis run --port URL [--network som|tkm|kmeans|ng] [--forgetting on|off] [--config FILE.toml]
                 [--set KEY=VALUE ...] [--log FILE.jsonl] [--checkpoint FILE] [--checkpoint-every SECONDS]
                 [--steps N] [--onboard]

One cycle per sensor frame, at the robot's own sensor rate (the robot samples on its timer; the
daemon waits for each frame): the frame goes to the agent (:class:`neotorch.neotaxis.Agent`), its wheel
command goes straight back to the robot (every cycle, zero speeds included, so the robot's watchdog
fires only when the daemon is gone), and then the cycle is written down: a ``frame`` record, a
``decision`` record when the agent acted, ``link`` records for link events, ``counters`` at least
once a second (:mod:`bridge.telemetry`), and a status line on stderr at most once a second. A log
that stops taking records (a full disk) is reported once on stderr; its records are dropped and
counted (``log_errors``), and the agent drives on.

The learned state is checkpointed every ``--checkpoint-every`` seconds (10) and at exit, by a
writer thread (:class:`bridge.checkpoint.CheckpointWriter`): the command path only copies the state.
An existing checkpoint is resumed on start; one that cannot be used stops the daemon with an error
(it is never overwritten).

It runs until SIGINT or SIGTERM (or ``--steps N`` cycles), then sends ``STOP``, writes the final
checkpoint and the last counters, closes the log and exits 0. Settings come from ``--config`` and
``--set`` (:mod:`sims.settings`); the flags are shorthands for keys (``--port`` is ``daemon.port``,
``--network`` is ``system.network``...) and override both. Exit codes: 0 done, 1 the robot could not be
reached, 2 bad settings, configuration or checkpoint.

With ``--onboard`` the robot's own chip decides (the onboard firmware) and the daemon watches it in protocol
v2, in the same loop (:class:`Bridge`): :mod:`bridge.monitor`.
"""

from __future__ import annotations

import argparse
import math
import signal
import sys
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path
from types import FrameType
from typing import Any, TextIO

import torch

from bridge.checkpoint import (
    CheckpointError,
    CheckpointWriter,
    load_checkpoint,
    load_onboard_checkpoint,
    restore,
    snapshot,
)
from bridge.protocol.host_link import Handshake, LinkChange, RequestFailed, RobotReset, Sample
from bridge.serial_robot import Reconnect, RobotEvent, SerialFrame, SerialRobot
from bridge.telemetry import StatusLine, TelemetryLog, open_log
from neotorch.neotaxis import DWELL, HOLD, READY, TURN, Agent, AgentStep, Neotaxis, NeotaxisConfig
from neotorch.neotaxis.networks import NETWORKS, network
from sims.settings import (
    DEFAULT_NETWORK,
    Settings,
    SettingsError,
    add_settings_flags,
    network_choices,
    read_settings,
)

__all__ = [
    "Bridge",
    "Daemon",
    "Shutdown",
    "build_agent",
    "build_system",
    "check_distinct_files",
    "check_in_a_folder",
    "configure",
    "event_record",
    "open_or_say",
    "open_robot",
    "require_version",
    "run",
    "serve",
    "shutdown_on_signals",
]

MODES = {READY: "ready", DWELL: "dwell", TURN: "turn", HOLD: "hold"}
#: How long one wait for a frame lasts before the daemon does its housekeeping (counters, status).
WAIT_S = 0.25


class Shutdown(Exception):
    """SIGINT or SIGTERM arrived: stop the robot, checkpoint, close the log."""


@contextmanager
def shutdown_on_signals() -> Iterator[None]:
    """While inside, the first SIGINT or SIGTERM raises :class:`Shutdown` (later ones are ignored)."""
    fired = False

    def handler(signum: int, frame: FrameType | None) -> None:
        nonlocal fired
        if not fired:
            fired = True
            raise Shutdown(signal.Signals(signum).name)

    previous = {s: signal.signal(s, handler) for s in (signal.SIGINT, signal.SIGTERM)}
    try:
        yield
    finally:
        for s, old in previous.items():
            signal.signal(s, old)


def check_distinct_files(**files: str | Path | None) -> None:
    """Refuse one file given for two of ``files`` (what each is -> its path; ``None``: not given).

    >>> check_distinct_files(log="run.jsonl", checkpoint="./run.jsonl", config=None)
    Traceback (most recent call last):
    ...
    sims.settings.SettingsError: the log and the checkpoint are one file ('./run.jsonl'): give each a file of its own

    Raises:
        SettingsError: two of them are the same file (the log's lines would go into the checkpoint, or
            the emulator's record and the log into one file).
    """
    seen: dict[Path, str] = {}
    for what, path in files.items():
        if path is None:
            continue
        same = seen.setdefault(Path(path).resolve(), what)
        if same != what:
            raise SettingsError("", f"the {same} and the {what} are one file ({str(path)!r}): give each a file of its own")


def check_in_a_folder(what: str, path: str | Path | None) -> None:
    """Refuse an output file whose folder does not exist (``None``: not given), before a run that would lose it.

    >>> check_in_a_folder("--log", "/no/such/folder/log.jsonl")
    Traceback (most recent call last):
    ...
    sims.settings.SettingsError: --log '/no/such/folder/log.jsonl': expected in a folder, there is no '/no/such/folder'
    """
    if path is not None and not Path(path).parent.is_dir():
        raise SettingsError("", f"{what} {str(path)!r}: expected in a folder, there is no {str(Path(path).parent)!r}")


def build_system(settings: NeotaxisConfig, sensors: int, seed: int) -> Neotaxis:
    """The neotaxis system of the ``[system]`` settings for one robot with ``sensors`` sensors, filters
    drawn from ``seed``.

    Raises:
        SettingsError: the filters refuse a setting, or cannot be built at this size (``units = 10**12``).

    >>> build_system(NeotaxisConfig(network="kmeans"), 4, seed=0).sensors
    4
    >>> build_system(NeotaxisConfig(network="kmeans", units=10**12), 4, seed=0)  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    sims.settings.SettingsError: system: the filters cannot be built with these settings (...)
    """
    generator = torch.Generator().manual_seed(seed)
    try:
        return Neotaxis(1, sensors, settings, generator=generator)
    except ValueError as error:
        raise SettingsError("system", str(error)) from error
    except RuntimeError as error:  # a size torch cannot allocate (units = 10**12)
        raise SettingsError("system", f"the filters cannot be built with these settings ({error})") from error


def build_agent(config: Settings, sensors: int, sensor_bearings: torch.Tensor) -> Agent:
    """The agent of ``config`` for one robot with ``sensors`` sensors, filters drawn from ``daemon.seed``.

    Raises:
        SettingsError: the filters refuse a ``[system]`` setting.
    """
    return Agent(build_system(config.system, sensors, config.daemon.seed), sensor_bearings, config.agent)


def open_robot(config: Settings, *, version: int = 1) -> SerialRobot:
    """The serial robot at ``daemon.port`` with the ``[link]`` settings, offered protocol ``version`` (waits for
    its handshake)."""
    if not config.daemon.port:
        raise SettingsError("", "no port: give --port URL or daemon.port in the configuration file")
    link = config.link
    return SerialRobot(
        config.daemon.port,
        config.daemon.baudrate,
        handshake_timeout_s=link.handshake_timeout_s,
        open_timeout_s=link.open_timeout_s,
        read_timeout_s=link.read_timeout_s,
        stale_periods=link.stale_periods,
        down_after_s=link.down_after_s,
        version=version,
    )


def open_or_say(command: str, opener: Callable[[], SerialRobot]) -> SerialRobot | int:
    """The robot ``opener`` opens, or the exit code after one line on stderr that says why not: 2 for a port
    that can never be a serial port, 1 for one that would not open or a robot that did not answer."""
    from bridge.serial_port import Disconnected, NotASerialPort

    try:
        return opener()
    except NotASerialPort as error:
        print(f"{command}: port {error}", file=sys.stderr)
        return 2
    except (Disconnected, ValueError) as error:
        print(f"{command}: {error}", file=sys.stderr)
        return 1


def require_version(robot: SerialRobot, version: int, needs: str) -> None:
    """Refuse a robot whose link and ``HELLO`` are below protocol ``version``; ``needs`` says what needed it.

    Raises:
        SettingsError: the robot answers in an older version only (its version and firmware id named).
    """
    hello = robot.link.hello
    assert hello is not None  # (an open robot has answered the handshake)
    if robot.link.version < version or hello.version < version:
        raise SettingsError(
            "",
            f"the robot at {robot.url} answers in protocol v{hello.version} only (firmware {hello.firmware_id:#06x}): "
            f"{needs}",
        )


def event_record(event: RobotEvent) -> dict[str, Any]:
    """The fields of the ``link`` record of one link event or reconnect."""
    if isinstance(event, LinkChange):
        return {"event": "state", "state": event.state.value, "previous": event.previous.value}
    if isinstance(event, Handshake):
        hello = event.hello
        return {
            "event": "handshake",
            "version": hello.version,
            "firmware": hello.firmware_id,
            "sensors": hello.sensors,
            "period_ms": hello.sample_period_ms,
            "watchdog_ms": hello.watchdog_ms,
        }
    if isinstance(event, RobotReset):
        return {"event": "robot_reset"}
    if isinstance(event, Reconnect):
        return {"event": "reconnect", "reason": event.reason}
    if isinstance(event, RequestFailed):
        return {"event": "request_failed", "request": type(event.request).__name__, "attempts": event.attempts}
    return {"event": type(event).__name__}


class Bridge:
    """The loop the daemon runs for one serial robot, whatever decides: frames in, records out, housekeeping.

    :meth:`cycle` waits for the robot's next frame, hands it to :meth:`act` (the subclass's: the host's
    agent, :class:`Daemon`; the onboard robot's monitor, :class:`bridge.monitor.Monitor`) and does the
    housekeeping: link records, counters once a second, periodic checkpoints (:meth:`checkpoint`), the
    status line. :meth:`close` stops the robot and writes the last checkpoint and counters.

    Args:
        robot: an open :class:`~bridge.serial_robot.SerialRobot`.
        log: where the telemetry goes.
        status: the stderr status line (``None``: none).
        writer: the checkpoint writer (``None``: no checkpoints).
        checkpoint_every: seconds (host clock) between periodic checkpoints.
        clock: host clock, monotonic seconds.
    """

    #: the command named in the messages on stderr
    command = "neotaxis run"

    def __init__(
        self,
        robot: SerialRobot,
        log: TelemetryLog,
        *,
        status: StatusLine | None = None,
        writer: CheckpointWriter | None = None,
        checkpoint_every: float = 10.0,
        clock: Callable[[], float] = time.monotonic,
    ) -> None:
        self.robot = robot
        self.log = log
        self.status = status
        self.writer = writer
        self.checkpoint_every = checkpoint_every
        self._clock = clock
        self.frames_handled = 0
        self.decisions = 0
        self.last_robot_ms: int | None = None
        self._log_error_reported = False
        now = clock()
        self._next_counters = now
        self._next_checkpoint = now + checkpoint_every

    def __repr__(self) -> str:
        return f"{type(self).__name__}({self.robot!r}, frames_handled={self.frames_handled}, decisions={self.decisions})"

    def run(self, steps: int | None = None, until_robot_ms: int | None = None) -> None:
        """Cycle until ``steps`` frames were handled, a frame at or after ``until_robot_ms``, or :class:`Shutdown`."""
        while steps is None or self.frames_handled < steps:
            sample = self.cycle()
            if sample is not None and until_robot_ms is not None and sample.robot_ms >= until_robot_ms:
                return

    def cycle(self) -> Sample | None:
        """Wait for the next frame (up to :data:`WAIT_S`), act on it, write it down; the frame's sample."""
        try:
            frame = self.robot.read(timeout_s=WAIT_S)
        except TimeoutError:
            self._housekeeping()
            return None
        self.act(frame)
        self.frames_handled += 1
        self.last_robot_ms = frame.sample.robot_ms
        self._housekeeping()
        return frame.sample

    def act(self, frame: SerialFrame) -> None:
        """Act on one frame and write its records (the subclass's)."""
        raise NotImplementedError

    def checkpoint(self) -> None:
        """A checkpoint is due (every ``checkpoint_every`` seconds, with a writer): the subclass's."""
        raise NotImplementedError

    def final_checkpoint(self) -> None:
        """The checkpoint handed to the writer at :meth:`close`, the robot's port closed: the subclass's."""
        raise NotImplementedError

    def on_event(self, event: RobotEvent) -> bool:
        """See one link event before it is logged; ``False`` keeps it out of the log (default: log it)."""
        return True

    def close(self) -> None:
        """Stop the robot, write the final checkpoint and counters (the caller closes the log's file)."""
        try:
            self.robot.close()
        finally:
            if self.writer is not None:
                self.final_checkpoint()
                self.writer.close()
                self._report_checkpoint_error()
            self._write_links()
            self._write_counters()
            self._report_log_error()
            if self.status is not None:
                self.status.show(self.status_text(), force=True)
                self.status.end()

    def counters(self) -> dict[str, int]:
        """The serial robot's counters and the daemon's own."""
        writer = self.writer
        return {
            **self.robot.counters(),
            "frames_handled": self.frames_handled,
            "decisions": self.decisions,
            "checkpoints_written": writer.written if writer is not None else 0,
            "checkpoint_errors": writer.errors if writer is not None else 0,
            "log_errors": self.log.errors,
        }

    def _write_links(self) -> None:
        for event in self.robot.pop_events():
            if self.on_event(event):
                self.log.write("link", **event_record(event))

    def _write_counters(self) -> None:
        self.log.write("counters", **self.counters())

    def _housekeeping(self) -> None:
        self._write_links()
        now = self._clock()
        if now >= self._next_counters:
            self._next_counters = now + 1.0
            self._write_counters()
        if self.writer is not None and now >= self._next_checkpoint:
            self._next_checkpoint = now + self.checkpoint_every
            self.checkpoint()
            self._report_checkpoint_error()
        self._report_log_error()
        if self.status is not None and self.status.due():
            self.status.show(self.status_text())

    def _report_log_error(self) -> None:
        if self.log.first_error is not None and not self._log_error_reported:
            self._log_error_reported = True
            print(
                f"{self.command}: telemetry log: cannot write ({self.log.first_error}); records are dropped and "
                "counted (log_errors)",
                file=sys.stderr,
            )

    def _report_checkpoint_error(self) -> None:
        if self.writer is not None and self.writer.last_error is not None:
            print(f"{self.command}: checkpoint failed: {self.writer.last_error}", file=sys.stderr)
            self.writer.last_error = None

    def status_text(self) -> str:
        """The status line: the link, robot time, frames, decisions and the line's counters."""
        c = self.robot.counters()
        robot_s = "-" if self.last_robot_ms is None else f"{self.last_robot_ms / 1000:.1f} s"
        return (
            f"{self.command}: link {self.robot.link.state.value}, robot {robot_s}, frames {self.frames_handled}, "
            f"decisions {self.decisions}, crc {c['crc_errors']}, framing {c['framing_errors']}, "
            f"gaps {c['seq_gaps']}, reconnects {c['reconnects']}, resets {c['robot_resets']}"
        )


class Daemon(Bridge):
    """The host's agent driving one serial robot, with telemetry and checkpoints (:class:`Bridge`'s loop).

    Args:
        robot: an open :class:`~bridge.serial_robot.SerialRobot`.
        agent: the agent (``B = 1``, as many sensors as the robot).
        log: where the telemetry goes.
        status: the stderr status line (``None``: none).
        writer: the checkpoint writer (``None``: no checkpoints).
        checkpoint_every: seconds (host clock) between periodic checkpoints.
        on_step: called with every frame's sample and the agent's step (after the wheels are sent).
        clock: host clock, monotonic seconds.
    """

    def __init__(
        self,
        robot: SerialRobot,
        agent: Agent,
        log: TelemetryLog,
        *,
        status: StatusLine | None = None,
        writer: CheckpointWriter | None = None,
        checkpoint_every: float = 10.0,
        on_step: Callable[[Sample, AgentStep], None] | None = None,
        clock: Callable[[], float] = time.monotonic,
    ) -> None:
        super().__init__(robot, log, status=status, writer=writer, checkpoint_every=checkpoint_every, clock=clock)
        self.agent = agent
        self.on_step = on_step

    def act(self, frame: SerialFrame) -> None:
        """The agent's step for the frame; its wheel command goes straight back to the robot."""
        step = self.agent.step(frame)
        self.robot.drive(step.wheels)  # first: nothing may stand between a frame and its command
        self._write_frame(frame.sample, step)
        if self.on_step is not None:
            self.on_step(frame.sample, step)

    def checkpoint(self) -> None:
        """Hand a copy of the agent's learned state to the writer (the writer's thread writes it)."""
        if self.writer is not None:
            self.writer.submit(snapshot(self.agent.system))

    final_checkpoint = checkpoint

    def _write_frame(self, sample: Sample, step: AgentStep) -> None:
        self.log.write(
            "frame",
            seq=sample.seq,
            robot_ms=sample.robot_ms,
            readings=list(sample.readings),
            novelty=[round(v, 6) for v in step.novelty[0].tolist()],
            mode=MODES[int(step.mode[0])],
            turn_done=bool(step.turn_done[0]),
        )
        sensor = int(step.decision[0])
        if sensor >= 0:
            self.decisions += 1
            self.log.write(
                "decision",
                seq=sample.seq,
                robot_ms=sample.robot_ms,
                sensor=sensor,
                turn_deg=round(math.degrees(float(step.turn[0])), 4),
            )


def configure(parser: argparse.ArgumentParser) -> None:
    """Add the flags of ``neotaxis run``."""
    add_agent_flags(parser)
    add_settings_flags(parser)
    parser.add_argument("--port", metavar="URL", help="the robot's serial port: a device, a pty, socket://HOST:PORT")
    parser.add_argument("--log", metavar="FILE.jsonl", help="telemetry, one JSON object per line")
    parser.add_argument("--checkpoint", metavar="FILE", help="learned state: resumed on start, written periodically")
    parser.add_argument(
        "--checkpoint-every", type=float, metavar="SECONDS", help="seconds between checkpoints (default 10)"
    )
    parser.add_argument("--steps", type=int, metavar="N", help="stop after N cycles (default: run until a signal)")
    parser.add_argument(
        "--onboard",
        action="store_true",
        help="the robot's own chip decides (the onboard firmware, protocol v2): log its telemetry, checkpoint and "
        "restore its learned state",
    )


def add_agent_flags(parser: argparse.ArgumentParser) -> None:
    """``--network`` and ``--forgetting`` (shared by ``run``, ``replay`` and ``demo``): ``system.network``
    and ``system.forgetting``."""
    parser.add_argument(
        "--network",
        choices=network_choices(),
        help=f"clustering network, system.network (ng: the Neural Gas; default {DEFAULT_NETWORK})",
    )
    parser.add_argument(
        "--forgetting", choices=("on", "off"), help="habituated synapses recover, system.forgetting (default on)"
    )


def agent_flags(args: argparse.Namespace) -> dict[str, tuple[str, Any]]:
    """The keys that :func:`add_agent_flags`' flags set, for :func:`sims.settings.read_settings`."""
    forgetting = None if args.forgetting is None else args.forgetting == "on"
    return {"system.network": ("--network", args.network), "system.forgetting": ("--forgetting", forgetting)}


def run(args: argparse.Namespace) -> int:
    """Run the daemon (with ``--onboard``, the onboard robot's monitor) until a signal or ``--steps``."""
    command = "neotaxis run --onboard" if args.onboard else "neotaxis run"
    try:
        if args.steps is not None and args.steps < 1:
            raise SettingsError("--steps", f"expected a positive number of cycles, got {args.steps}")
        if args.onboard and (args.network or args.forgetting):
            raise SettingsError(
                "--onboard",
                "the robot's own parameter block sets its network and forgetting: --network and --forgetting are "
                "for the host's agent",
            )
        flags = {
            **agent_flags(args),
            "daemon.port": ("--port", args.port),
            "daemon.log": ("--log", args.log),
            "daemon.checkpoint": ("--checkpoint", args.checkpoint),
            "daemon.checkpoint_every": ("--checkpoint-every", args.checkpoint_every),
        }
        config = read_settings(args, Settings(), flags=flags).settings
        if not config.daemon.port:
            raise SettingsError("", "no port: give --port URL or daemon.port in the configuration file")
        if not args.onboard and network(config.system.network).onboard is not None:
            raise SettingsError(
                "system.network",
                f"expected a network the host runs ({', '.join(n for n, s in NETWORKS.items() if s.onboard is None)}), "
                f"got {config.system.network!r}: the onboard networks run on the robot's chip (neotaxis emulate "
                "--hc11 --onboard, neotaxis demo --hc11 --onboard, neotaxis run --onboard)",
            )
        check_distinct_files(configuration=args.config, log=config.daemon.log, checkpoint=config.daemon.checkpoint)
        path = config.daemon.checkpoint
        checkpoint = None
        if path is not None and Path(path).exists():
            checkpoint = load_onboard_checkpoint(path) if args.onboard else load_checkpoint(path)
        check_in_a_folder("checkpoint", path)  # (or every checkpoint, the last too, is lost)
    except (SettingsError, CheckpointError) as error:
        print(f"{command}: {error}", file=sys.stderr)
        return 2
    if args.onboard:
        from bridge.monitor import VERSION, prepare_monitor

        prepare, version = prepare_monitor(config, checkpoint), VERSION
    else:
        prepare, version = _prepare_daemon(config, checkpoint), 1
    with shutdown_on_signals():
        try:
            return serve(config, args.steps, prepare, version=version, command=command)
        except Shutdown:
            return 0  # a signal before the robot was open: nothing to stop or save


#: what :func:`serve` does with the robot once open: its checks and restores (raising :class:`SettingsError`,
#: :class:`CheckpointError` or ``ValueError``), and then the maker of the loop from its log and checkpoint writer
Prepare = Callable[[SerialRobot], Callable[[TelemetryLog, CheckpointWriter | None], Bridge]]


def _prepare_daemon(config: Settings, checkpoint: dict[str, Any] | None) -> Prepare:
    """The host's agent for the robot, its learned state from ``checkpoint``."""

    def prepare(robot: SerialRobot) -> Callable[[TelemetryLog, CheckpointWriter | None], Bridge]:
        agent = build_agent(config, robot.sensors, robot.sensor_bearings)
        if checkpoint is not None:
            restore(agent.system, checkpoint)
        every = config.daemon.checkpoint_every
        return lambda log, writer: Daemon(
            robot, agent, log, status=StatusLine(), writer=writer, checkpoint_every=every
        )

    return prepare


def serve(config: Settings, steps: int | None, prepare: Prepare, *, version: int = 1, command: str = "neotaxis run") -> int:
    """Open the robot at ``daemon.port`` (protocol ``version``), ``prepare`` the loop, run it until a signal
    or ``steps`` cycles, close it; the exit code (0 done, 1 the robot could not be reached, 2 bad settings,
    configuration or checkpoint; ``command`` names the messages on stderr)."""
    robot = open_or_say(command, lambda: open_robot(config, version=version))
    if isinstance(robot, int):
        return robot
    file: TextIO | None = None
    try:
        hello = robot.link.hello
        if hello is not None and not config.link.down_after_s * 1000 > hello.sample_period_ms:
            raise SettingsError(
                "link.down_after_s",
                f"expected more than the robot's sample period ({hello.sample_period_ms} ms), got "
                f"{config.link.down_after_s:g} s: the link would go down and be reopened between any two frames",
            )
        make = prepare(robot)
        if config.daemon.log is not None:
            file = open_log(config.daemon.log)  # (closed in finally)
    except (CheckpointError, OSError, ValueError) as error:
        robot.close()
        print(f"{command}: {error}", file=sys.stderr)
        return 2
    writer = CheckpointWriter(config.daemon.checkpoint) if config.daemon.checkpoint is not None else None
    bridge = make(TelemetryLog(file), writer)
    try:
        bridge.run(steps)
    except Shutdown:
        pass
    finally:
        try:
            bridge.close()
        finally:
            if file is not None:
                try:
                    file.close()
                except OSError:
                    pass  # what it still held was dropped and counted (reported above)
    return 0
