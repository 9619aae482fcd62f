"""The serial port: the one module of the project that imports :mod:`serial` (pyserial).

:class:`SerialPort` opens any URL :func:`serial.serial_for_url` knows (a device path such as
``/dev/ttyUSB0`` or a pseudo-terminal, ``socket://host:port``, ``rfc2217://host:port``, ``loop://``)
with an exclusive lock where the port has one, and turns every way a port can vanish (pyserial's
exceptions, an ``OSError``, a device that "reports readiness to read but returned no data", a
socket peer that closed) into one :class:`Disconnected` error. :func:`open_with_backoff` reopens a
port that went away, waiting longer after each failure.

A port that can never be a serial port (a folder, a regular file, a device that is not a terminal
such as ``/dev/null``, a URL of no known kind or without a host and port) is :class:`NotASerialPort`,
at once: no backoff would make it one. Nothing waits without a bound: a read waits at most its
timeout, and so does a write (one that cannot go out in time, because the other end does not read,
is :class:`WriteTimeout`). Messages name the port and say what went wrong in words of their own,
never pyserial's internals.

>>> port = SerialPort("loop://", baudrate=9600, timeout=0.01)
>>> port.write(b"\\x00ping\\x00")
>>> port.read()
b'\\x00ping\\x00'
>>> port.read()
b''
>>> port.close()
"""

from __future__ import annotations

import errno
import os
import re
import select
import stat
import time
from collections.abc import Callable
from dataclasses import dataclass

import serial

__all__ = [
    "Backoff",
    "Disconnected",
    "NotASerialPort",
    "SerialPort",
    "WriteTimeout",
    "check_port",
    "open_with_backoff",
]

#: URL schemes pyserial opens that name a host and a port
_NETWORK_SCHEMES = ("socket", "rfc2217")
#: URL schemes pyserial opens
_SCHEMES = ("socket", "rfc2217", "loop", "spy", "hwgrep", "alt", "cp2110")
_HOST_PORT = re.compile(r"^(\[[0-9A-Fa-f:.]+\]|[^:/?\[\]]+):([0-9]{1,5})(?:[/?].*)?$")


class Disconnected(ConnectionError):
    """The port could not be opened, or went away while open (unplugged, closed by the peer)."""


class NotASerialPort(ValueError):
    """A port that can never be opened as a serial port (retrying will not help): the message says why."""


class WriteTimeout(TimeoutError):
    """A write could not go out within the port's timeout (the other end does not read); some of it may have."""


def check_port(url: str) -> None:
    """Refuse ``url`` at once if it can never be a serial port; a device that is missing now may come.

    >>> check_port("socket://:")
    Traceback (most recent call last):
    ...
    bridge.serial_port.NotASerialPort: 'socket://:': expected socket://HOST:PORT with a port number from 1 to 65535
    >>> check_port("/dev/ttyUSB7")  # not there (yet): a USB adapter may be plugged in

    Raises:
        NotASerialPort: a URL of no known kind, a network URL without a host and port, a folder, or a file
            that is not a device.
    """
    scheme, sep, rest = url.partition("://")
    if sep:
        if scheme not in _SCHEMES:
            raise NotASerialPort(
                f"{url!r}: unknown kind of port {scheme + '://'!r}; known: {', '.join(s + '://' for s in _SCHEMES)}"
            )
        match = _HOST_PORT.match(rest)
        if scheme in _NETWORK_SCHEMES and (match is None or not 1 <= int(match.group(2)) <= 65535):
            raise NotASerialPort(f"{url!r}: expected {scheme}://HOST:PORT with a port number from 1 to 65535")
        return
    try:
        mode = os.stat(url).st_mode
    except OSError:
        return  # missing (or unreadable) now: it may come (a USB adapter plugged in, an emulator started)
    if stat.S_ISDIR(mode):
        raise NotASerialPort(f"{url!r}: a folder, not a serial port")
    if not stat.S_ISCHR(mode):
        raise NotASerialPort(
            f"{url!r}: a file, not a serial port (expected a terminal device such as /dev/ttyUSB0)"
        )


def _is_terminal(path: str) -> bool:
    """Whether the device at ``path`` is a terminal (``False`` if it cannot be opened to tell)."""
    try:
        fd = os.open(path, os.O_RDWR | os.O_NOCTTY | os.O_NONBLOCK)
    except OSError:
        return True  # cannot tell: busy or not permitted now, which may change
    try:
        return os.isatty(fd)
    finally:
        os.close(fd)


def _reason(url: str, error: BaseException) -> str:
    """What went wrong, without pyserial's wording around it (``[Errno 2] could not open port ...``)."""
    number = error.args[0] if error.args and isinstance(error.args[0], int) else getattr(error, "errno", None)
    if isinstance(number, int) and number in errno.errorcode:
        return os.strerror(number)
    text = str(error)
    for prefix in (f"Could not open port {url}: ", f"could not open port {url}: "):
        text = text.removeprefix(prefix)
    return re.sub(r"\[Errno \d+\] ", "", text) or type(error).__name__


class SerialPort:
    """An open serial port that reads what has arrived and raises :class:`Disconnected` when it goes.

    Args:
        url: a device path or a pyserial URL (``socket://``, ``rfc2217://``, ``loop://``).
        baudrate: the line speed (8N1).
        timeout: how long :meth:`read` waits for a first byte, and :meth:`write` at most, in seconds.
            Keep it near one sample period (50 ms at 20 Hz): longer delays the caller's liveness checks.

    Raises:
        NotASerialPort: ``url`` can never be a serial port (:func:`check_port`, or a device that is not
            a terminal).
        Disconnected: the port cannot be opened now (missing, busy, refused).
    """

    def __init__(self, url: str, baudrate: int = 9600, *, timeout: float = 0.05) -> None:
        self.url = url
        self.baudrate = baudrate
        self.timeout = timeout
        check_port(url)
        try:
            self._serial = serial.serial_for_url(
                url, baudrate=baudrate, timeout=timeout, write_timeout=timeout, exclusive=True
            )
            # a device or a plain socket is written here, on its descriptor: pyserial's own write timeout also
            # fires when the write went out whole but the process was not scheduled in time (a busy machine)
            self._fd = self._serial.fileno() if "://" not in url or url.startswith("socket://") else None
        except (serial.SerialException, OSError, ValueError) as error:
            if "://" not in url and os.path.exists(url) and not _is_terminal(url):
                raise NotASerialPort(
                    f"{url!r}: a device that is not a terminal, not a serial port"
                ) from error
            raise Disconnected(f"cannot open {url} at {baudrate} baud: {_reason(url, error)}") from error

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
            raise Disconnected(f"{self.url}: {_reason(self.url, error)}") from error
        return data

    def write(self, data: bytes) -> None:
        """Send ``data``, waiting at most the port's ``timeout`` for room to send it.

        Raises:
            WriteTimeout: not all of it went out in time (the other end does not read).
            Disconnected: the port went away.
        """
        try:
            if self._fd is None:
                self._serial.write(data)
                return
            view, ends = memoryview(data), time.monotonic() + self.timeout
            while view:
                if not select.select([], [self._fd], [], max(0.0, ends - time.monotonic()))[1]:
                    raise WriteTimeout(f"{self.url}: {len(view)} of {len(data)} bytes not sent within {self.timeout} s")
                try:
                    view = view[os.write(self._fd, view) :]
                except BlockingIOError:
                    pass  # full again already: wait once more
        except WriteTimeout:
            raise  # (a TimeoutError is an OSError: not a vanished port)
        except serial.SerialTimeoutException as error:
            raise WriteTimeout(f"{self.url}: {len(data)} bytes not sent within {self.timeout} s") from error
        except (serial.SerialException, OSError, ValueError) as error:  # (ValueError: a descriptor closed under us)
            raise Disconnected(f"{self.url}: {_reason(self.url, error)}") from error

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
        NotASerialPort: ``url`` can never be a serial port (at once, without retrying).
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
