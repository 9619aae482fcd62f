"""Helpers for the bridge tests that start real processes: the repository root, the environment that
makes the checkout importable in a child process, and the emulated robot started, read and stopped.

Every helper bounds its time, and :func:`emulator` stops its process on the way out, also on failure.
"""

from __future__ import annotations

import os
import select
import signal
import subprocess
import sys
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
ENV = {**os.environ, "PYTHONPATH": os.pathsep.join(filter(None, [str(ROOT), os.environ.get("PYTHONPATH")]))}
START_TIMEOUT_S = 60.0


def stop_process(process: subprocess.Popen[str], how: int = signal.SIGTERM) -> int:
    """Send ``how`` to a running ``process``, wait up to 15 s (then kill it); returns its exit status."""
    if process.poll() is None:
        process.send_signal(how)
    try:
        return process.wait(15)
    except subprocess.TimeoutExpired:
        process.kill()
        return process.wait()


def first_line(process: subprocess.Popen[str], what: str) -> str:
    """The first line ``process`` prints on stdout, within :data:`START_TIMEOUT_S`."""
    assert process.stdout is not None
    ready, _, _ = select.select([process.stdout], [], [], START_TIMEOUT_S)
    if not ready:
        raise AssertionError(f"{what} printed nothing within {START_TIMEOUT_S} s")
    line = process.stdout.readline().strip()
    if not line:
        raise AssertionError(f"{what} exited (rc {process.poll()}) before printing its first line")
    return line


def unplug(process: subprocess.Popen[str], link: Path) -> None:
    """Kill the emulator ``process`` serving its pseudo-terminal at ``link`` (SIGKILL: it has no last words) and
    take the link away, as an unplugged adapter's device node goes: a link left to the freed pseudo-terminal would
    lead to whichever process is given its number next (another test run on the same machine, say)."""
    process.send_signal(signal.SIGKILL)
    process.wait(10)
    link.unlink(missing_ok=True)


@contextmanager
def emulator(tmp_path: Path, *args: str) -> Iterator[tuple[str, subprocess.Popen[str]]]:
    """Start ``neotaxis emulate ARGS``; yield the port or URL it printed and the process.

    Its stderr goes to ``tmp_path / "emulator.stderr"``, quoted when it prints no port.
    """
    log = tmp_path / "emulator.stderr"
    with log.open("w") as stderr:
        process = subprocess.Popen(
            [sys.executable, "-m", "bridge", "emulate", *args],
            stdout=subprocess.PIPE,
            stderr=stderr,
            text=True,
            cwd=ROOT,
            env=ENV,
        )
        try:
            try:
                line = first_line(process, "the emulator")
            except AssertionError as error:
                raise AssertionError(f"{error}: {log.read_text()}") from None
            yield line, process
        finally:
            stop_process(process)
