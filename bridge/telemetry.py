"""The daemon's telemetry: JSON Lines records, flushed as written, and a status line refreshed at most once a second.

Every record is one JSON object on one line with a ``type`` and ``host_s`` (seconds on the host's
monotonic clock since the daemon started):

=============  ====================================================================================
``frame``      every sensor frame: ``seq``, ``robot_ms`` (the robot's timestamp, unwrapped), ``readings``
               (8-bit counts), ``novelty`` (per sensor), ``mode`` (``ready``, ``turn`` or ``hold``
               after the frame), ``turn_done`` (a comparator-driven turn ended at this frame); from an
               onboard robot (``run --onboard``, :mod:`bridge.monitor`) also ``winner`` and ``new`` per
               sensor, ``mode`` ``host`` for a robot in host mode (``novelty``, ``winner``, ``new`` null)
``decision``   a sensor the agent acted on: ``seq``, ``robot_ms``, ``sensor``, ``turn_deg``
``link``       a link event, logged once: ``event`` is ``state`` (with ``state`` and ``previous``),
               ``handshake`` (the robot's ``version``, ``firmware``, ``sensors``, ``period_ms``),
               ``robot_reset``, ``reconnect`` (with ``reason``) or ``request_failed``; with ``--onboard``
               also ``state_read`` (with ``robot_ms``, the span it was read over), ``state_restored``
               (with ``mode``) and ``state_failed`` (with ``transfer`` and ``reason``)
``counters``   at least once a second: the serial robot's integer counters (``crc_errors``,
               ``framing_errors``, ``oversize``, ``unknown_type``, ``seq_gaps``, ``reconnects``, the
               robot's flags...) and the daemon's own (``frames_handled``, ``decisions``,
               ``checkpoints_written``, ``checkpoint_errors``, ``log_errors``)
=============  ====================================================================================

:func:`read_records` reads such a file back (for replay and the tests), skipping a torn last line.

Example:
    >>> import io
    >>> out = io.StringIO()
    >>> log = TelemetryLog(out, clock=iter([0.0, 0.5]).__next__)
    >>> log.write("decision", seq=7, robot_ms=1250, sensor=1, turn_deg=90.0)
    >>> out.getvalue()
    '{"type": "decision", "host_s": 0.5, "seq": 7, "robot_ms": 1250, "sensor": 1, "turn_deg": 90.0}\\n'
"""

from __future__ import annotations

import json
import os
import sys
import time
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any, TextIO

__all__ = ["RECORD_TYPES", "StatusLine", "TelemetryLog", "open_log", "read_records"]

#: The ``type`` of every record the daemon writes.
RECORD_TYPES = ("frame", "decision", "link", "counters")


class TelemetryLog:
    """JSON Lines telemetry into ``file`` (``None``: records are dropped), each line flushed as written.

    A record the file will not take (a full disk, a vanished drive) is dropped and counted: telemetry
    never stops the robot's agent.

    Args:
        file: an open text file (the caller closes it), or ``None``.
        clock: host clock, monotonic seconds; ``host_s`` counts from its first reading.

    Attributes:
        written: records written.
        errors: records dropped because the file would not take them; ``first_error`` says why.
    """

    def __init__(self, file: TextIO | None, *, clock: Callable[[], float] = time.monotonic) -> None:
        self.file = file
        self._clock = clock
        self._start = clock()
        self.written = 0
        self.errors = 0
        self.first_error: str | None = None

    def __repr__(self) -> str:
        return f"TelemetryLog({getattr(self.file, 'name', self.file)!r}, written={self.written}, errors={self.errors})"

    def write(self, kind: str, **fields: Any) -> None:
        """Write one record of type ``kind`` (one of :data:`RECORD_TYPES`) with ``fields``."""
        if kind not in RECORD_TYPES:
            raise ValueError(f"TelemetryLog.write: unknown record type {kind!r}; valid: {', '.join(RECORD_TYPES)}")
        host_s = round(self._clock() - self._start, 6)
        if self.file is None:
            return
        try:
            self.file.write(json.dumps({"type": kind, "host_s": host_s, **fields}) + "\n")
            self.file.flush()
        except OSError as error:
            self.errors += 1
            self.first_error = self.first_error or f"{getattr(self.file, 'name', self.file)}: {error}"
            return
        self.written += 1


class StatusLine:
    """A one-line status on ``stream`` (default stderr), shown at most once per ``every`` seconds.

    On a terminal the line is redrawn in place; otherwise each status is a line of its own.
    """

    def __init__(
        self,
        stream: TextIO | None = None,
        *,
        every: float = 1.0,
        clock: Callable[[], float] = time.monotonic,
    ) -> None:
        self.stream = stream if stream is not None else sys.stderr
        self.every = every
        self._clock = clock
        self._last = -float("inf")
        self._tty = self.stream.isatty()

    def due(self) -> bool:
        """Whether a status may be shown now."""
        return self._clock() - self._last >= self.every

    def show(self, text: str, *, force: bool = False) -> bool:
        """Show ``text`` if a second has passed since the last one (or ``force``); whether it was shown."""
        if not (force or self.due()):
            return False
        self._last = self._clock()
        self.stream.write(f"\r\x1b[K{text}" if self._tty else f"{text}\n")
        self.stream.flush()
        return True

    def end(self) -> None:
        """End a redrawn line with a newline (on a terminal)."""
        if self._tty:
            self.stream.write("\n")
            self.stream.flush()


def open_log(path: str | Path) -> TextIO:
    r"""``path`` opened to append JSON Lines to (created if missing), after cutting off a torn last line.

    A writer killed mid-line leaves a last line without its newline; :func:`read_records` skips it,
    but a record appended to it would make one line that no reader can take, in the middle of the file.

    >>> import tempfile
    >>> log = Path(tempfile.mkdtemp()) / "log.jsonl"
    >>> _ = log.write_text('{"type": "frame"}\n{"type": "fra')
    >>> with open_log(log) as handle:
    ...     _ = handle.write('{"type": "link"}\n')
    >>> log.read_text()
    '{"type": "frame"}\n{"type": "link"}\n'
    """
    with Path(path).open("ab+") as raw:
        end = raw.seek(0, os.SEEK_END)
        if end and (raw.seek(end - 1), raw.read(1))[1] != b"\n":
            keep, position = 0, end  # back to just after the last newline (none: the whole file is torn)
            while position > 0:
                start = max(0, position - 4096)
                raw.seek(start)
                newline = raw.read(position - start).rfind(b"\n")
                if newline >= 0:
                    keep = start + newline + 1
                    break
                position = start
            raw.truncate(keep)
    return Path(path).open("a", encoding="utf-8")


def read_records(path: str | Path, kind: str | None = None) -> Iterator[dict[str, Any]]:
    """The records of a JSON Lines file, optionally only those of ``type`` ``kind``.

    A last line cut short (a writer killed mid-line) is skipped; any other line that is not a JSON
    object is an error naming its line number.

    Raises:
        ValueError: a line other than the last is not a JSON object.
    """
    with Path(path).open(encoding="utf-8") as handle:
        lines = handle.read().split("\n")
    for number, line in enumerate(lines, 1):
        if not line.strip():
            continue
        try:
            record = json.loads(line)
        except json.JSONDecodeError as error:
            if number == len(lines):
                return  # torn last line (no newline after it)
            raise ValueError(f"{path}:{number}: not a JSON object ({error})") from error
        except (ValueError, RecursionError) as error:  # a number of over 4300 digits; arrays nested too deep
            raise ValueError(f"{path}:{number}: not a JSON object ({error})") from error
        if not isinstance(record, dict):
            raise ValueError(f"{path}:{number}: expected a JSON object, got {type(record).__name__}")  # noqa: TRY004
        if kind is None or record.get("type") == kind:
            yield record
