"""Port B and the motor outputs: the firmware's pins turned into wheel speeds for the simulated robot.

Pins (``bridge/firmware/README.md``): PA6 (OC2) is the left motor's enable/PWM input, PA5 (OC3) the
right's; PB0 and PB1 select reverse for the left and right motor. A wheel's speed, as a signed fraction
of full speed, is the duty of its enable pin (:meth:`bridge.hc11.timer.Timer.duty`), negated when its
reverse bit is set. Port B is an output-only latch in single-chip mode.

>>> from bridge.hc11.timer import Timer
>>> timer = Timer(); motors = MotorOutputs(timer)
>>> motors.write(0, 0x01)
>>> timer.write(0, 0x0D, 0x60); timer.write(0, 0x0C, 0x40); timer.write(0, 0x20, 0xA0)
>>> timer.write(0, 0x16, 0); timer.write(0, 0x17, 0); timer.write(0, 0x18, 0x80); timer.write(0, 0x19, 0)
>>> motors.wheels()
(-0.5, 0.0)
"""

from __future__ import annotations

from bridge.hc11.registers import PORTB, Reader, Untimed, Writer
from bridge.hc11.timer import Timer

LEFT_REVERSE, RIGHT_REVERSE = 0x01, 0x02
LEFT_COMPARE, RIGHT_COMPARE = 2, 3


class MotorOutputs(Untimed):
    """Port B's latch and the two motor drivers it and the timer's PWM pins feed."""

    def __init__(self, timer: Timer) -> None:
        self.timer = timer
        self.reset(0)

    def reset(self, now: int) -> None:
        self.portb = 0

    def registers(self) -> dict[int, tuple[Reader | None, Writer | None]]:
        return {PORTB: (lambda now: self.portb, self.write)}

    def write(self, now: int, value: int) -> None:
        self.portb = value

    def wheels(self) -> tuple[float, float]:
        """(left, right) wheel speeds in [-1, 1] of full speed."""
        left = self.timer.duty(LEFT_COMPARE) * (-1.0 if self.portb & LEFT_REVERSE else 1.0)
        right = self.timer.duty(RIGHT_COMPARE) * (-1.0 if self.portb & RIGHT_REVERSE else 1.0)
        return left + 0.0, right + 0.0
