"""The emulator's end of the line: a pseudo-terminal or a loopback TCP listener, never blocking.

Both ends have the same small interface, :class:`End`: ``url`` (what the host opens), ``fileno()``
(to wait on), ``read()`` and ``write()`` that never block (bytes the host is not there to take are
lost, as on a cable with nobody at the other end), ``reopen()`` (a simulated unplug) and ``close()``.

* :class:`PtyEnd`: a pseudo-terminal pair in raw mode from the start (no echo, no CR/NL
  translation). The emulator keeps the slave open too, so the pty survives the host closing and
  reopening it. ``reopen()`` closes both sides (the host's reads fail) and makes a new pty, under a
  new ``/dev/pts/N``; an optional ``link`` is a symbolic link kept pointing at the current one (it
  replaces a symbolic link there, never a file or folder).
* :class:`TcpEnd`: a listener that serves one host at a time; ``reopen()`` drops the host's connection.
  On ``::1`` (the IPv6 loopback) its URL is ``socket://[::1]:PORT``.
"""

from __future__ import annotations

import errno
import os
import socket
import tty
from pathlib import Path
from typing import Protocol

__all__ = ["End", "PtyEnd", "TcpEnd", "parse_tcp_address"]

_READ_SIZE = 4096


class End(Protocol):
    """The emulator's end of the line."""

    @property
    def url(self) -> str: ...

    def fileno(self) -> int: ...

    def read(self) -> bytes: ...

    def write(self, data: bytes) -> None: ...

    def reopen(self) -> None: ...

    def close(self) -> None: ...


class PtyEnd:
    """A raw pseudo-terminal; the host opens :attr:`url` (``link`` if given, else ``/dev/pts/N``)."""

    def __init__(self, link: Path | None = None) -> None:
        if link is not None and link.exists() and not link.is_symlink():
            # a symbolic link is replaced (a stale one from an emulator that was killed); anything else is kept
            raise FileExistsError(errno.EEXIST, "exists and is not a symbolic link (the pty's link would replace it)", str(link))
        self.link = link
        self._master = -1
        self._slave = -1
        self.path = ""
        self._open()

    def __repr__(self) -> str:
        return f"PtyEnd(path={self.path!r}, link={str(self.link) if self.link else None!r})"

    @property
    def url(self) -> str:
        return str(self.link) if self.link else self.path

    def fileno(self) -> int:
        return self._master

    def _open(self) -> None:
        master, slave = os.openpty()
        tty.setraw(slave)
        os.set_blocking(master, False)
        self._master, self._slave = master, slave
        self.path = os.ttyname(slave)
        if self.link is not None:
            temporary = self.link.with_name(f".{self.link.name}.{os.getpid()}")
            temporary.unlink(missing_ok=True)
            temporary.symlink_to(self.path)
            temporary.replace(self.link)  # atomic: the link never points nowhere

    def read(self) -> bytes:
        try:
            return os.read(self._master, _READ_SIZE)
        except BlockingIOError:
            return b""
        except OSError as error:
            if error.errno == errno.EIO:
                return b""
            raise

    def write(self, data: bytes) -> None:
        try:
            os.write(self._master, data)
        except (BlockingIOError, OSError):
            pass  # a full pty buffer: the host is not reading

    def reopen(self) -> None:
        self._close_fds()
        self._open()

    def _close_fds(self) -> None:
        for fd in (self._slave, self._master):
            if fd >= 0:
                os.close(fd)
        self._master = self._slave = -1

    def close(self) -> None:
        self._close_fds()
        if self.link is not None and self.link.is_symlink() and os.readlink(self.link) == self.path:
            self.link.unlink()


def parse_tcp_address(text: str) -> tuple[str, int]:
    """``HOST:PORT`` as a pair; only loopback hosts are accepted (the emulator is for this machine).

    >>> parse_tcp_address("127.0.0.1:0")
    ('127.0.0.1', 0)
    """
    host, sep, port = text.rpartition(":")
    if not sep or not port.isdigit() or not 0 <= int(port) <= 65535:
        raise ValueError(f"--tcp: expected HOST:PORT such as 127.0.0.1:5555, got {text!r}")
    if host not in ("127.0.0.1", "localhost", "::1"):
        raise ValueError(
            f"--tcp: the emulator listens on loopback only (127.0.0.1, localhost, ::1), got {host!r}"
        )
    return host, int(port)


class TcpEnd:
    """A loopback TCP listener serving one host at a time; :attr:`url` is ``socket://HOST:PORT``."""

    def __init__(self, host: str = "127.0.0.1", port: int = 0) -> None:
        family = socket.AF_INET6 if ":" in host else socket.AF_INET  # ::1, the IPv6 loopback
        self._listener = socket.create_server((host, port), family=family)
        self._listener.setblocking(False)
        self.host, self.port = self._listener.getsockname()[:2]
        self._client: socket.socket | None = None

    def __repr__(self) -> str:
        return f"TcpEnd({self.url!r}, connected={self._client is not None})"

    @property
    def url(self) -> str:
        host = f"[{self.host}]" if ":" in self.host else self.host  # an IPv6 address goes in brackets
        return f"socket://{host}:{self.port}"

    def fileno(self) -> int:
        return (self._client or self._listener).fileno()

    def read(self) -> bytes:
        if self._client is None:
            try:
                self._client, _ = self._listener.accept()
            except BlockingIOError:
                return b""
            self._client.setblocking(False)
        try:
            data = self._client.recv(_READ_SIZE)
        except BlockingIOError:
            return b""
        except OSError:
            data = b""
        if not data:
            self.reopen()  # the host closed its end
        return data

    def write(self, data: bytes) -> None:
        if self._client is None:
            return
        try:
            self._client.send(data)
        except BlockingIOError:
            pass
        except OSError:
            self.reopen()

    def reopen(self) -> None:
        if self._client is not None:
            self._client.close()
            self._client = None

    def close(self) -> None:
        self.reopen()
        self._listener.close()
