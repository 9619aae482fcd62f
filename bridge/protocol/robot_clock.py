"""The robot's time as the host keeps it: 16-bit stamps unwrapped, never going back, across resets.

A ``SENSORS`` frame carries the robot's millisecond counter at its sampling instant, 16 bits, wrapping
every 65.536 s. :class:`RobotClock` turns the stamps of the frames the host receives into robot time
(``docs/protocol.md``, *Robot time on the host*). With ``last`` the stamp of the last sample taken and
``d = (stamp - last) mod 65536``:

* ``d = 0``: the same instant again, a **duplicate**: dropped.
* ``1 <= d < 32768``: the next sample: robot time moves on by ``d`` ms.
* ``d >= 32768``: the stamp is behind the last one, **out of order** (a late or replayed frame): dropped.
  The first sample after the link was down or the port reopened is the exception: it is taken as
  ``d`` ms later, however far (an outage may last up to a wrap).
* After a reset (:meth:`RobotClock.restart`) the first sample is taken at the last sample's robot time
  plus its stamp (at least 1 ms later): the new robot's counter started from 0 at a reset that came
  after the last sample.
* :data:`WENT_BACK_FRAMES` frames in a row behind the last sample, with consecutive sequence numbers
  and stamps that step forward among themselves, are a robot whose clock went back: a reset that no
  ``HELLO`` and no flag announced (:attr:`Drop.WENT_BACK`; the caller restarts the clock and takes the
  frame again).

Robot time therefore never goes back and never runs ahead of the robot's own: after an outage longer
than a wrap, it is behind by the wraps it could not see.

>>> clock = RobotClock()
>>> [clock.take(seq, stamp) for seq, stamp in [(1, 65500), (2, 14), (2, 14), (3, 10), (4, 64)]]
[65500, 65550, <Drop.DUPLICATE: 'duplicate'>, <Drop.OUT_OF_ORDER: 'out of order'>, 65600]
>>> clock.restart()
>>> clock.take(0, 50)
65650
"""

from __future__ import annotations

import enum

__all__ = ["WENT_BACK_FRAMES", "WRAP_MS", "Drop", "RobotClock", "unwrap_ms"]

WRAP_MS = 65536  #: a stamp wraps every 65.536 s
_HALF_WRAP_MS = WRAP_MS // 2
#: frames in a row behind the last sample, stepping forward among themselves, that show a clock that went back
WENT_BACK_FRAMES = 3


def unwrap_ms(last: int, time_ms: int) -> int:
    """The unwrapped time of a 16-bit stamp ``time_ms`` that follows the unwrapped time ``last``.

    >>> unwrap_ms(65500, 20)
    65556
    """
    return last + (time_ms - last) % WRAP_MS


class Drop(enum.Enum):
    """Why :meth:`RobotClock.take` did not take a frame."""

    DUPLICATE = "duplicate"  #: the stamp of the last sample again
    OUT_OF_ORDER = "out of order"  #: a stamp behind the last sample's
    WENT_BACK = "went back"  #: the robot's clock went back: it reset


class RobotClock:
    """Robot time of the samples a host takes, in ms (see the module docstring for the rule).

    Attributes:
        robot_ms: robot time of the last sample taken (``None`` before any).
    """

    def __init__(self) -> None:
        self.robot_ms: int | None = None
        self._last: int | None = None  # stamp of the last sample taken
        self._rejoin = True  # the next stamp may step any distance forward
        self._restarted = False  # the robot reset since the last sample
        self._behind: list[tuple[int, int]] = []  # (seq, stamp) of the frames in a row behind the last sample

    def __repr__(self) -> str:
        return f"RobotClock(robot_ms={self.robot_ms}, last_stamp={self._last})"

    def rejoin(self) -> None:
        """The link was down or the port reopened: the next stamp may be any distance ahead."""
        self._rejoin = True

    def restart(self) -> None:
        """The robot reset after the last sample: its counter started again from 0."""
        self._restarted = True
        self._behind.clear()

    def take(self, seq: int, stamp: int) -> int | Drop:
        """The robot time of a frame numbered ``seq`` and stamped ``stamp``, or why it is dropped."""
        if self._last is None or self.robot_ms is None:
            return self._taken(stamp, stamp)
        if self._restarted:
            return self._taken(stamp, self.robot_ms + max(stamp, 1))
        step = (stamp - self._last) % WRAP_MS
        if step == 0:
            return Drop.DUPLICATE
        if step >= _HALF_WRAP_MS and not self._rejoin:
            return self._behind_by(seq, stamp)
        return self._taken(stamp, self.robot_ms + step)

    def _behind_by(self, seq: int, stamp: int) -> Drop:
        if self._behind:
            previous_seq, previous_stamp = self._behind[-1]
            if (seq - previous_seq) % 256 != 1 or not 0 < (stamp - previous_stamp) % WRAP_MS < _HALF_WRAP_MS:
                self._behind.clear()
        self._behind.append((seq, stamp))
        if len(self._behind) >= WENT_BACK_FRAMES:
            return Drop.WENT_BACK
        return Drop.OUT_OF_ORDER

    def _taken(self, stamp: int, robot_ms: int) -> int:
        self._last, self.robot_ms = stamp, robot_ms
        self._rejoin = self._restarted = False
        self._behind.clear()
        return robot_ms
