"""``neotaxis program``: the onboard robot's parameter block, programmed over its serial line (protocol v2).

::

    neotaxis program --port URL [--network som|kmeans|tkm] [--forgetting on|off] [--seed N]
                     [--turn-ms MS,MS,MS,MS] [--start onboard|host] [--baud 9600] [--dry-run]

The block (``docs/onboard.md``, "How it starts") holds the network the chip runs, its settings, the turn time per
sensor (the robot's calibration) and the mode it starts in after a reset. This command builds it with the
project's settings for ``--network`` (:meth:`neotorch.neotaxis.onboard.OnboardParams.for_network`) and programs it
(:meth:`bridge.protocol.state_transfer.StateTransfer.program`): the robot goes to host mode (it stands still), each
of the 34 bytes is programmed into its EEPROM and read back, its filters relearn from the new seed (what they had
learned belongs to the old block), and it goes to the ``--start`` mode, as after a reset. About 3 s at 9600 baud.

stdout gets one line: the block programmed, as hex. ``--dry-run`` prints it without opening a port. Exit codes: 0
programmed, 1 the robot could not be reached, 2 bad flags, a robot that speaks protocol v1 only, or a byte the
robot refused or did not take (the message says which).
"""

from __future__ import annotations

import argparse
import sys
import time

__all__ = ["configure", "run"]

#: host seconds the whole programming may take (34 EEPROM bytes of about 40 ms each, with retries)
PROGRAM_TIMEOUT_S = 30.0


def configure(parser: argparse.ArgumentParser) -> None:
    """Add the ``program`` flags."""
    parser.add_argument("--port", metavar="URL", help="the robot's serial port: a device, a pty, socket://HOST:PORT")
    parser.add_argument("--baud", type=int, default=9600, help="the line's baud rate (9600)")
    parser.add_argument("--network", default="som", choices=("som", "kmeans", "tkm"), help="the chip's network (som)")
    parser.add_argument("--forgetting", default="on", choices=("on", "off"), help="habituated synapses recover (on)")
    parser.add_argument("--seed", type=int, default=0, help="seed of the chip's generator: initial weights, dither (0)")
    parser.add_argument(
        "--turn-ms",
        metavar="MS,MS,MS,MS",
        help="milliseconds of turning to face each sensor, + counter-clockwise, 0 no turn (default 0,471,942,-471: "
        "the simulated robot's 191 degrees a second)",
    )
    parser.add_argument(
        "--start", default="onboard", choices=("onboard", "host"), help="the mode after a reset (and now): onboard"
    )
    parser.add_argument("--dry-run", action="store_true", help="print the block, open no port")


def run(args: argparse.Namespace) -> int:
    """Program the block (or print it, ``--dry-run``)."""
    from neotorch.neotaxis.onboard import OnboardParams
    from sims.settings import check_baudrate, check_seed

    try:
        check_baudrate(args.baud)
        check_seed(args.seed)
        turns = _turn_ms(args.turn_ms)
        start = 1 if args.start == "onboard" else 0
        changes = {} if turns is None else {"turn_ms": turns}
        params = OnboardParams.for_network(
            args.network, forgetting=args.forgetting == "on", seed=args.seed, start_mode=start, **changes
        )
        if not args.dry_run and not args.port:
            raise ValueError("no port: give --port URL (or --dry-run)")
    except ValueError as error:
        print(f"neotaxis program: {error}", file=sys.stderr)
        return 2
    block = params.to_eeprom()[:35]
    if not args.dry_run:
        code = _program(args.port, args.baud, block, start)
        if code:
            return code
    print(block.hex(" "))
    return 0


def _turn_ms(text: str | None) -> tuple[int, ...] | None:
    """The ``--turn-ms`` values (``None``: not given).

    Raises:
        ValueError: not four integers.
    """
    if text is None:
        return None
    try:
        values = tuple(int(part) for part in text.split(","))
    except ValueError:
        values = ()
    if len(values) != 4:
        raise ValueError(f"--turn-ms: expected four integers (milliseconds per sensor), got {text!r}")
    return values


def _program(port: str, baud: int, block: bytes, start: int) -> int:
    """Program ``block`` onto the robot at ``port``; the exit code."""
    from bridge.daemon import open_or_say, require_version
    from bridge.protocol.state_transfer import StateTransfer
    from bridge.serial_robot import SerialRobot
    from sims.settings import SettingsError

    robot = open_or_say("neotaxis program", lambda: SerialRobot(port, baud, version=2))
    if isinstance(robot, int):
        return robot
    try:
        try:
            require_version(robot, 2, "it has no parameter block to program")
        except SettingsError as error:
            print(f"neotaxis program: {error}", file=sys.stderr)
            return 2
        transfer = StateTransfer.program(block, start)
        for request in transfer.start():
            robot.request(request)
        deadline = time.monotonic() + PROGRAM_TIMEOUT_S
        while not transfer.finished and time.monotonic() < deadline:
            try:
                robot.read(timeout_s=0.25)  # (the frames meanwhile are passed over)
            except TimeoutError:
                pass
            for event in robot.pop_events():
                for request in transfer.take(event):
                    robot.request(request)
        if not transfer.done:
            why = transfer.failure or f"not done within {PROGRAM_TIMEOUT_S:g} s"
            print(f"neotaxis program: {why}", file=sys.stderr)
            return 2
        return 0
    finally:
        robot.close()
