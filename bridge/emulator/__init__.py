"""The emulated serial robot: a robot behind a real pseudo-terminal or a loopback TCP port.

The front (:class:`~bridge.emulator.emulator.Emulator`: the line, byte pacing, ``--speed``,
faults, the ``--record`` file) is kept apart from the robot behind it, any
:class:`~bridge.emulator.backend.RobotBackend`: the Python robot
(:class:`~bridge.emulator.simulated.SimulatedRobot`) or a 68HC11 board model. ``neotaxis emulate``
(:mod:`bridge.emulator.command`) runs it as a process of its own.
"""

from bridge.emulator.backend import RobotBackend, Truth
from bridge.emulator.emulator import Emulator
from bridge.emulator.faults import FaultInjector, FaultSpec
from bridge.emulator.pacing import Pacer
from bridge.emulator.recorder import Recorder
from bridge.emulator.transport import End, PtyEnd, TcpEnd

__all__ = [
    "Emulator",
    "End",
    "FaultInjector",
    "FaultSpec",
    "Pacer",
    "PtyEnd",
    "Recorder",
    "RobotBackend",
    "TcpEnd",
    "Truth",
]
