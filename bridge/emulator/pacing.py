"""Bytes out at the baud rate, in robot time: what a UART does and a pseudo-terminal does not.

Each byte takes ``10 / baud`` seconds of robot time on the line (8N1) and is delivered when its
last bit would arrive; bytes queued while the line is busy wait their turn.

>>> pacer = Pacer(9600)
>>> pacer.push(b"abc", t=1.0)
>>> pacer.pop_due(1.0015), round(pacer.next_due() or 0, 6)
(b'a', 1.002083)
>>> pacer.pop_due(2.0)
b'bc'
"""

from __future__ import annotations

from collections import deque

from bridge.protocol.codec import wire_time

__all__ = ["Pacer"]


class Pacer:
    """A queue of bytes, each due when a line at ``baudrate`` would have finished sending it."""

    def __init__(self, baudrate: int) -> None:
        if not isinstance(baudrate, int) or baudrate <= 0:
            raise ValueError(f"Pacer: expected a positive integer baud rate, got {baudrate!r}")
        self.baudrate = baudrate
        self.byte_time = wire_time(1, baudrate)
        self._queue: deque[tuple[float, int]] = deque()
        self._line_free = 0.0

    def __len__(self) -> int:
        return len(self._queue)

    def push(self, data: bytes, t: float) -> None:
        """Queue ``data``, handed to the line at robot time ``t``."""
        for byte in data:
            self._line_free = max(self._line_free, t) + self.byte_time
            self._queue.append((self._line_free, byte))

    def pop_due(self, t: float) -> bytes:
        """The bytes fully on the wire by robot time ``t``, in order."""
        out = bytearray()
        while self._queue and self._queue[0][0] <= t:
            out.append(self._queue.popleft()[1])
        return bytes(out)

    def next_due(self) -> float | None:
        """When the next byte is due (``None`` if none is queued)."""
        return self._queue[0][0] if self._queue else None

    def clear(self) -> None:
        """Drop everything queued (the line was cut)."""
        self._queue.clear()
