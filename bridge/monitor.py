"""``neotaxis run --onboard``: the bridge daemon watching a robot whose own chip decides (protocol v2).

::

    neotaxis run --onboard --port URL [--log FILE.jsonl] [--checkpoint FILE] [--checkpoint-every SECONDS]
                 [--steps N] [--config FILE.toml] [--set KEY=VALUE ...]

The robot runs the onboard firmware (``docs/onboard.md``): it classifies, decides and turns by itself. The
daemon speaks protocol v2 to it (a robot that answers in v1 only is refused, exit 2) and, one cycle per frame
(:class:`bridge.daemon.Bridge`'s loop), writes the same JSON Lines records as ``neotaxis run``
(:mod:`bridge.telemetry`) from the robot's ``TELEMETRY``: a ``frame`` record per sample with the robot's
``novelty`` (its 8-bit efficacy / 255), ``winner`` and ``new`` per sensor and its ``mode`` (``start`` for its
warm-up, ``ready``, ``turn``, ``hold``; ``host`` for a robot in host mode, whose frames are ``SENSORS``),
``decision`` records for the sensors it acted on (``turn_deg`` the sensor's bearing: the chip turns by its
own calibrated time), ``link`` and ``counters`` records as ever, and ``link`` records of the state's
transfers: ``state_read``, ``state_restored``, ``state_failed`` (with ``reason``).

* **Checkpoints**: with ``--checkpoint``, every ``--checkpoint-every`` seconds (10) the daemon reads the
  robot's learned state (384 bytes in 32 requests, about 1.5 s at 9600 baud, while the robot goes on: a mix
  of consecutive cycles, :mod:`bridge.protocol.state_transfer`) and hands it to the checkpoint writer
  (:func:`bridge.checkpoint.onboard_snapshot`); at exit once more.
* **Restores**: a checkpoint that exists is restored onto the robot at start (it must come from a robot of
  the same firmware), and whenever the robot resets (it forgets everything) the last state read or restored
  is written back: host mode, 48 writes, onboard mode again if it was in it. Until a restore is done no
  state is read, so a checkpoint never holds what a reset robot relearned from nothing.
* **The link watchdog**: the host link's liveness and reconnects are ``neotaxis run``'s; a robot in host mode
  (while a restore writes its state, or one that starts so) gets a ``STOP`` for each frame, which feeds its
  link watchdog (its motors are stopped in host mode anyway) until the daemon goes. In onboard mode the chip
  drives and has no link watchdog: the daemon sends nothing.

The status line and the exit codes are ``neotaxis run``'s.
"""

from __future__ import annotations

import math
import sys
import time
from collections.abc import Callable
from typing import Any

from bridge.checkpoint import CheckpointWriter, onboard_snapshot, onboard_state
from bridge.daemon import Bridge, Prepare, require_version
from bridge.protocol.host_link import ConfigDone, RequestFailed, RobotReset, StateReply
from bridge.protocol.messages import StateRequest, StateWrite, Telemetry
from bridge.protocol.state_transfer import MODE_ONBOARD, StateTransfer, TransferKind
from bridge.serial_robot import RobotEvent, SerialFrame, SerialRobot
from bridge.telemetry import StatusLine, TelemetryLog
from neotorch.angles import wrap_angle
from sims.settings import Settings

__all__ = ["ONBOARD_MODES", "VERSION", "Monitor", "prepare_monitor"]

#: the telemetry's mode field -> the ``mode`` of a frame record
ONBOARD_MODES = {0: "ready", 1: "turn", 2: "hold", 3: "start"}
#: how long :meth:`Monitor.close` waits for a transfer in progress and then the last read, host seconds
CLOSE_WAIT_S = 15.0
#: host seconds between tries of a restore that failed
RESTORE_RETRY_S = 1.0
VERSION = 2  #: the protocol version the monitor speaks


class Monitor(Bridge):
    """The daemon of ``neotaxis run --onboard``: logs an onboard robot's telemetry, checkpoints and restores
    its learned state (see the module's docstring).

    Args:
        robot: an open :class:`~bridge.serial_robot.SerialRobot` of ``version=2``, handshaken in version 2.
        log: where the telemetry goes.
        state: the learned state to restore at once (from a checkpoint), ``None``: none.
        status, writer, checkpoint_every, clock: as :class:`~bridge.daemon.Bridge`'s.

    Raises:
        sims.settings.SettingsError: the robot is not handshaken in protocol v2.

    Attributes:
        state: the last learned state read from the robot or restored onto it (``None`` before any).
        transfer: the read or restore in progress (``None``: none).
        reads, restores, failures: transfers done and failed.
    """

    command = "neotaxis run --onboard"

    def __init__(
        self,
        robot: SerialRobot,
        log: TelemetryLog,
        *,
        state: bytes | None = None,
        status: StatusLine | None = None,
        writer: CheckpointWriter | None = None,
        checkpoint_every: float = 10.0,
        clock: Callable[[], float] = time.monotonic,
    ) -> None:
        require_version(robot, VERSION, "the monitor needs a robot handshaken in protocol v2")
        super().__init__(robot, log, status=status, writer=writer, checkpoint_every=checkpoint_every, clock=clock)
        assert robot.link.hello is not None
        self.firmware = robot.link.hello.firmware_id
        self.state = state
        self.transfer: StateTransfer | None = None
        self.reads = self.restores = self.failures = 0
        self.mode = "start"
        self._restore_due = state is not None
        self._next_restore = clock()
        self._read_from: int | None = None

    def act(self, frame: SerialFrame) -> None:
        """Write the frame's records: the robot's own novelty, winners, decision and mode."""
        sample = frame.sample
        telemetry = sample.telemetry
        turning = self.mode == "turn"
        if telemetry is None:  # host mode: SENSORS, no filters running
            self.mode = "host"
            self.robot.stop()  # feeds its link watchdog; its motors are stopped in host mode
            novelty: list[float] | None = None
            winner: list[int] | None = None
            new: list[bool] | None = None
        else:
            self.mode = ONBOARD_MODES[telemetry.mode]
            novelty = [round(n / 255, 6) for n in telemetry.novelty]
            winner = [w & 0x7F for w in telemetry.winner]
            new = [bool(w & 0x80) for w in telemetry.winner]
        self.log.write(
            "frame",
            seq=sample.seq,
            robot_ms=sample.robot_ms,
            readings=list(sample.readings),
            novelty=novelty,
            winner=winner,
            new=new,
            mode=self.mode,
            turn_done=turning and self.mode != "turn",
        )
        if telemetry is not None and telemetry.decision >= 0:
            self._write_decision(sample.seq, sample.robot_ms, telemetry)

    def _write_decision(self, seq: int, robot_ms: int, telemetry: Telemetry) -> None:
        self.decisions += 1
        sensor, bearings = telemetry.decision, self.robot.sensor_bearings
        turn_deg = round(math.degrees(wrap_angle(float(bearings[sensor]))), 4) if sensor < len(bearings) else None
        self.log.write("decision", seq=seq, robot_ms=robot_ms, sensor=sensor, turn_deg=turn_deg)

    def on_event(self, event: RobotEvent) -> bool:
        """Reset -> a restore is due; answers go to the transfer in progress (and stay out of the log)."""
        if isinstance(event, RobotReset):
            self._restore_due = self.state is not None
            self._next_restore = self._clock()
        transfer = self.transfer
        if transfer is not None:
            for request in transfer.take(event):
                self.robot.request(request)
            if transfer.finished:
                self._finish(transfer)
        plumbing = isinstance(event, StateReply | ConfigDone) or (
            isinstance(event, RequestFailed) and isinstance(event.request, StateRequest | StateWrite)
        )
        return not plumbing

    def _housekeeping(self) -> None:
        super()._housekeeping()
        if self.transfer is None and self._restore_due and self._ready() and self._clock() >= self._next_restore:
            assert self.state is not None
            self._start(StateTransfer.restore(self.state))

    def checkpoint(self) -> None:
        """Start a read of the robot's learned state (handed to the writer when whole)."""
        if self.transfer is None and not self._restore_due and self._ready():
            self._start(StateTransfer.read())

    def final_checkpoint(self) -> None:
        """Nothing more: every read, :meth:`close`'s last one too, went to the writer as it finished."""

    def close(self) -> None:
        """Finish a transfer in progress (a restore leaves the robot in host mode until it is done), read the
        state once more (with a checkpoint), stop reading and close (bounded by :data:`CLOSE_WAIT_S`)."""
        try:
            deadline = self._clock() + CLOSE_WAIT_S
            self._wait(deadline)
            if self.writer is not None and not self._restore_due and self._ready():
                self._start(StateTransfer.read())
                read = self.transfer
                self._wait(deadline)
                if read is not None and not read.done:
                    print(f"{self.command}: the last read of the robot's state did not finish: the last checkpoint "
                          "stays", file=sys.stderr)  # fmt: skip
        finally:
            super().close()

    def counters(self) -> dict[str, int]:
        """:class:`~bridge.daemon.Bridge`'s counters and the state's transfers."""
        return {
            **super().counters(),
            "state_reads": self.reads,
            "state_restores": self.restores,
            "state_failures": self.failures,
        }

    def status_text(self) -> str:
        """:class:`~bridge.daemon.Bridge`'s status, with the robot's mode and the state's transfers."""
        return f"{super().status_text()}, mode {self.mode}, reads {self.reads}, restores {self.restores}"

    def _ready(self) -> bool:
        """The link is handshaken in version 2: requests of version 2 will be understood."""
        link = self.robot.link
        return link.handshaken and link.version >= VERSION

    def _wait(self, deadline: float) -> None:
        while self.transfer is not None and self._clock() < deadline:
            self.cycle()

    def _start(self, transfer: StateTransfer) -> None:
        self.transfer = transfer
        self._read_from = self.last_robot_ms
        for request in transfer.start():
            self.robot.request(request)

    def _finish(self, transfer: StateTransfer) -> None:
        self.transfer = None
        if transfer.failure is not None:
            self.failures += 1
            self.robot.link.cancel(transfer.outstanding())
            self.log.write("link", event="state_failed", transfer=transfer.kind.value, reason=transfer.failure)
            if transfer.kind is TransferKind.RESTORE:
                self._next_restore = self._clock() + RESTORE_RETRY_S
            return
        self.state = transfer.data
        if transfer.kind is TransferKind.RESTORE:
            self.restores += 1
            self._restore_due = False
            self.log.write("link", event="state_restored", mode="onboard" if transfer.mode == MODE_ONBOARD else "host")
            return
        self.reads += 1
        span = [self._read_from, self.last_robot_ms]
        self.log.write("link", event="state_read", robot_ms=span)
        if self.writer is not None:
            self.writer.submit(self._snapshot(transfer.data))

    def _snapshot(self, state: bytes) -> dict[str, Any]:
        first = self._read_from if self._read_from is not None else 0
        last = self.last_robot_ms if self.last_robot_ms is not None else first
        mode = 0 if self.mode == "host" else MODE_ONBOARD
        return onboard_snapshot(state, firmware=self.firmware, robot_ms=(first, last), mode=mode)


def prepare_monitor(config: Settings, checkpoint: dict[str, Any] | None) -> Prepare:
    """The monitor for the robot (:func:`bridge.daemon.serve`'s ``prepare``), with the state of an onboard
    ``checkpoint`` to restore.

    Raises (from the function returned):
        sims.settings.SettingsError: the robot answers in protocol v1 only.
        CheckpointError: the checkpoint was read from a robot of another firmware.
    """

    def prepare(robot: SerialRobot) -> Callable[[TelemetryLog, CheckpointWriter | None], Bridge]:
        require_version(robot, VERSION, "--onboard needs a robot with the onboard firmware (protocol v2)")
        hello = robot.link.hello
        assert hello is not None
        state = onboard_state(checkpoint, hello.firmware_id) if checkpoint is not None else None
        every = config.daemon.checkpoint_every
        return lambda log, writer: Monitor(
            robot, log, state=state, status=StatusLine(), writer=writer, checkpoint_every=every
        )

    return prepare
