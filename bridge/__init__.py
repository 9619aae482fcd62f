"""The bridge between the neotaxis agent and a robot on a serial line.

A versioned serial protocol (sans-I/O codec and link state machine), the host-side bridge
daemon, an emulated serial robot, and reference firmware for a 68HC11 robot.
"""

from __future__ import annotations

from typing import Any

__all__ = ["SerialRobot"]


def __getattr__(name: str) -> Any:
    """``bridge.SerialRobot``, imported on first use (so ``neotaxis --help`` does not load torch)."""
    if name == "SerialRobot":
        from bridge.serial_robot import SerialRobot

        return SerialRobot
    raise AttributeError(f"module 'bridge' has no attribute {name!r}")
