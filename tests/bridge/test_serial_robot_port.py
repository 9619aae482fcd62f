"""The serial port wrapper over real pseudo-terminals, loopback sockets and ``loop://``."""

from __future__ import annotations

import os
import socket
import tty
from collections.abc import Iterator
from pathlib import Path

import pytest

from bridge.serial_port import Backoff, Disconnected, NotASerialPort, SerialPort, open_with_backoff


@pytest.fixture
def pty_pair() -> Iterator[tuple[int, str]]:
    """A raw pseudo-terminal: the master fd (the robot's end) and the slave's path (the host's port)."""
    master, slave = os.openpty()
    tty.setraw(slave)
    path = os.ttyname(slave)
    os.close(slave)
    try:
        yield master, path
    finally:
        try:
            os.close(master)
        except OSError:
            pass


def read_until(port: SerialPort, size: int) -> bytes:
    data = b""
    for _ in range(100):
        data += port.read()
        if len(data) >= size:
            break
    return data


def test_pty_reads_and_writes_raw_bytes(pty_pair: tuple[int, str]) -> None:
    master, path = pty_pair
    port = SerialPort(path, 9600, timeout=0.05)
    try:
        os.write(master, b"\x00\r\n\x03\x11\x00")
        assert read_until(port, 6) == b"\x00\r\n\x03\x11\x00"  # raw: no echo, no CR/NL translation
        port.write(b"\x00\x7f\r\x00")
        assert os.read(master, 100) == b"\x00\x7f\r\x00"
        assert port.read() == b""
    finally:
        port.close()


def test_second_exclusive_open_fails(pty_pair: tuple[int, str]) -> None:
    _, path = pty_pair
    port = SerialPort(path)
    try:
        with pytest.raises(Disconnected, match=f"cannot open {path}"):
            SerialPort(path)
    finally:
        port.close()


def test_vanished_pty_is_disconnected(pty_pair: tuple[int, str]) -> None:
    master, path = pty_pair
    port = SerialPort(path, timeout=0.05)
    os.close(master)
    with pytest.raises(Disconnected, match=path):
        for _ in range(20):
            port.read()
    port.close()
    port.close()  # closing twice, or a vanished port, never raises


def test_missing_device() -> None:
    with pytest.raises(Disconnected, match="cannot open /dev/does-not-exist at 9600 baud"):
        SerialPort("/dev/does-not-exist")
    with pytest.raises(NotASerialPort, match="'nonsense://x': unknown kind of port 'nonsense://'; known: socket://,"):
        SerialPort("nonsense://x")


def test_socket_peer_closing_is_disconnected() -> None:
    with socket.create_server(("127.0.0.1", 0)) as server:
        port = SerialPort(f"socket://127.0.0.1:{server.getsockname()[1]}", timeout=0.05)
        peer, _ = server.accept()
        with peer:
            peer.sendall(b"\x00abc\x00")
            assert read_until(port, 5) == b"\x00abc\x00"
            port.write(b"xy")
            assert peer.recv(10) == b"xy"
        with pytest.raises(Disconnected):
            for _ in range(20):
                port.read()
        port.close()


def test_open_with_backoff_waits_longer_each_time_and_gives_up() -> None:
    now = [0.0]
    sleeps: list[float] = []

    def sleep(seconds: float) -> None:
        sleeps.append(seconds)
        now[0] += seconds

    with pytest.raises(Disconnected):
        open_with_backoff(
            "/dev/does-not-exist",
            give_up_after_s=1.0,
            backoff=Backoff(initial_s=0.1, max_s=0.4),
            sleep=sleep,
            clock=lambda: now[0],
        )
    assert sleeps == pytest.approx([0.1, 0.2, 0.4, 0.3])  # the fourth wait is cut to end at 1 s: a last try there


def test_open_with_backoff_opens_when_the_port_comes_back(pty_pair: tuple[int, str], tmp_path: Path) -> None:
    _, path = pty_pair
    link = tmp_path / "robot"
    tries: list[float] = []

    def sleep(seconds: float) -> None:
        tries.append(seconds)
        if len(tries) == 2:
            os.symlink(path, link)

    port = open_with_backoff(str(link), sleep=sleep, backoff=Backoff(initial_s=0.01))
    port.close()
    assert tries == [0.01, 0.02]
