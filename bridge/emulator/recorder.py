"""The emulator's ground truth, one JSON object per ``SENSORS`` frame the robot sent (``--record FILE.jsonl``).

Fields (flushed line by line):

================  ==============================================================================
``t``             robot time of the frame, s: its timestamp unwrapped is ``t * 1000`` ms
``frame_seq``     the frame's sequence number
``heading_deg``   the robot's true heading, degrees counter-clockwise, in ``[-180, 180)``
``lights``        per light, whether it shone at that instant
``cmd_seq``       the ``seq`` of the last ``WHEELS`` or ``STOP`` the robot applied (from the frame)
``wheels``        ``[left, right]`` wheel speeds in force from that instant on, fractions of full speed
``watchdog``      whether the link watchdog had stopped the motors (the frame's ``WATCHDOG`` flag)
``behind_ms``     robot ms the robot had fallen behind the wall clock by then, in all (0 while it kept
                  up; see :mod:`bridge.emulator.emulator`)
================  ==============================================================================

The recorder reads the robot's bytes as the robot sent them, before any injected fault, and pairs
each ``SENSORS`` frame with the backend's :class:`~bridge.emulator.backend.Truth` of the same instant.
Nothing on the line can interrupt those bytes, so they are decoded as one unbroken stream, each chunk
taking its wire time after the one before: a board that lags the front on a busy host hands a frame over
in slices far apart in the front's time, and no frame is dropped for that.
"""

from __future__ import annotations

import json
from typing import TextIO

from bridge.emulator.backend import Truth
from bridge.protocol.codec import FrameDecoder, wire_time
from bridge.protocol.messages import Direction, Flags, Sensors

__all__ = ["Recorder"]


class Recorder:
    """Writes one line per ``SENSORS`` frame to ``file`` (a text file, left open for the caller to close).

    Args:
        file: where the JSON lines go.
        baudrate: the line's baud rate (frames from a backend that trickles bytes may be split).
    """

    def __init__(self, file: TextIO, baudrate: int = 9600) -> None:
        self.file = file
        self.baudrate = baudrate
        self.decoder = FrameDecoder(Direction.ROBOT_TO_HOST, baudrate)
        self._truths: list[Truth] = []
        self._wire_s = 0.0  # the robot's bytes back to back on the wire
        self.written = 0

    def tap(self, robot_bytes: bytes, truths: list[Truth], t: float, *, behind_ms: int = 0) -> None:
        """Record the ``SENSORS`` frames in ``robot_bytes`` with their ``truths`` (``behind_ms``: how far the
        robot has fallen behind the wall clock, in all); ``t``, the front's robot time when the bytes were
        handed over, does not bear on decoding them (see above)."""
        self._truths += truths
        self._wire_s += wire_time(len(robot_bytes), self.baudrate)
        for frame in self.decoder.feed(robot_bytes, self._wire_s):
            message = frame.message
            if not isinstance(message, Sensors):
                continue
            while self._truths and self._truths[0].robot_ms % 65536 != message.time_ms:
                self._truths.pop(0)  # an instant whose frame never came (or came before recording began)
            if not self._truths:
                continue
            truth = self._truths.pop(0)
            line = {
                "t": truth.robot_ms / 1000,
                "frame_seq": frame.seq,
                "heading_deg": round(truth.heading_deg, 4),
                "lights": list(truth.lights),
                "cmd_seq": message.cmd_seq,
                "wheels": [round(w, 6) for w in truth.wheels],
                "watchdog": bool(message.flags & Flags.WATCHDOG),
                "behind_ms": behind_ms,
            }
            self.file.write(json.dumps(line) + "\n")
            self.file.flush()
            self.written += 1
