"""The bridge between the neotaxis agent and a robot on a serial line.

A versioned serial protocol (sans-I/O codec and link state machine), the host-side bridge
daemon, an emulated serial robot, and reference firmware for a 68HC11 robot.
"""
