"""The serial port: the one module of the project that imports :mod:`serial` (pyserial).

:class:`SerialPort` opens any URL :func:`serial.serial_for_url` knows (a device path such as
``/dev/ttyUSB0`` or a pseudo-terminal, ``socket://host:port``, ``rfc2217://host:port``, ``loop://``)
with an exclusive lock where the port has one, and turns every way a port can vanish (pyserial's
exceptions, an ``OSError``, a device that "reports readiness to read but returned no data", a
socket peer that closed) into one :class:`Disconnected` error. :func:`open_with_backoff` reopens a
port that went away, waiting longer after each failure.

>>> port = SerialPort("loop://", baudrate=9600, timeout=0.01)
>>> port.write(b"\\x00ping\\x00")
>>> port.read()
b'\\x00ping\\x00'
>>> port.read()
b''
>>> port.close()
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass

import serial

__all__ = ["Backoff", "Disconnected", "SerialPort", "open_with_backoff"]


class Disconnected(ConnectionError):
    """The port could not be opened, or went away while open (unplugged, closed by the peer)."""


class SerialPort:
    """An open serial port that reads what has arrived and raises :class:`Disconnected` when it goes.

    Args:
        url: a device path or a pyserial URL (``socket://``, ``rfc2217://``, ``loop://``).
        baudrate: the line speed (8N1).
        timeout: how long :meth:`read` waits for a first byte, in seconds. Keep it near one
            sample period (50 ms at 20 Hz): longer delays the caller's liveness checks.

    Raises:
        Disconnected: the port cannot be opened (missing, busy, refused).
    """

    def __init__(self, url: str, baudrate: int = 9600, *, timeout: float = 0.05) -> None:
        self.url = url
        self.baudrate = baudrate
        self.timeout = timeout
        try:
            self._serial = serial.serial_for_url(url, baudrate=baudrate, timeout=timeout, exclusive=True)
        except (serial.SerialException, OSError, ValueError) as error:
            raise Disconnected(f"cannot open {url} at {baudrate} baud: {error}") from error

    def __repr__(self) -> str:
        return f"SerialPort({self.url!r}, baudrate={self.baudrate}, timeout={self.timeout})"

    def read(self, timeout: float | None = None) -> bytes:
        """The bytes that have arrived, waiting for the first up to the port's ``timeout`` (or ``timeout``
        seconds here, if shorter); ``b""`` if none came.

        Raises:
            Disconnected: the port went away.
        """
        wait = self.timeout if timeout is None else min(self.timeout, max(0.0, timeout))
        try:
            if self._serial.timeout != wait:
                self._serial.timeout = wait
            data: bytes = self._serial.read(1)
            if data:
                waiting = self._serial.in_waiting
                if waiting:
                    data += self._serial.read(waiting)
        except (serial.SerialException, OSError) as error:
            raise Disconnected(f"{self.url}: {error}") from error
        return data

    def write(self, data: bytes) -> None:
        """Send ``data``.

        Raises:
            Disconnected: the port went away.
        """
        try:
            self._serial.write(data)
        except (serial.SerialException, OSError) as error:
            raise Disconnected(f"{self.url}: {error}") from error

    def close(self) -> None:
        """Close the port; never raises (closing a vanished port is not an error)."""
        try:
            self._serial.close()
        except (serial.SerialException, OSError):
            pass


@dataclass
class Backoff:
    """Exponential backoff: ``initial_s``, doubling after each failure, at most ``max_s``.

    >>> backoff = Backoff(initial_s=0.1, max_s=0.5)
    >>> [backoff.next_delay() for _ in range(5)]
    [0.1, 0.2, 0.4, 0.5, 0.5]
    """

    initial_s: float = 0.05
    max_s: float = 1.0
    _next: float | None = None

    def next_delay(self) -> float:
        """The delay before the next try (and doubles the one after)."""
        delay = self.initial_s if self._next is None else self._next
        self._next = min(delay * 2, self.max_s)
        return delay

    def reset(self) -> None:
        """Start again from ``initial_s`` (after a success)."""
        self._next = None


def open_with_backoff(
    url: str,
    baudrate: int = 9600,
    *,
    timeout: float = 0.05,
    give_up_after_s: float | None = None,
    backoff: Backoff | None = None,
    sleep: Callable[[float], None] = time.sleep,
    clock: Callable[[], float] = time.monotonic,
) -> SerialPort:
    """Open ``url``, trying again with :class:`Backoff` delays until it opens.

    Args:
        give_up_after_s: keep trying for this long (``None``: never give up): the last wait is cut
            short so that the last try falls at the limit; 0 tries once.

    Raises:
        Disconnected: the port did not open within ``give_up_after_s``.
    """
    backoff = backoff or Backoff()
    start = clock()
    while True:
        try:
            port = SerialPort(url, baudrate, timeout=timeout)
        except Disconnected:
            delay = backoff.next_delay()
            if give_up_after_s is not None:
                left = start + give_up_after_s - clock()
                if left <= 0:
                    raise
                delay = min(delay, left)
            sleep(delay)
        else:
            backoff.reset()
            return port
