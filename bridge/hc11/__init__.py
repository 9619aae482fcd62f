"""An emulated 68HC11 board: the ``m68hc11`` CPU core with our own peripherals, running the firmware image.

:class:`Board` is the chip (:mod:`.board`: reset, interrupts, the WAI idle skip, one peripheral per
module); :class:`Hc11Robot` is the board as a robot on a serial line. The board model stands alone: it
imports neither torch nor :mod:`sims`; :mod:`bridge.emulator.hc11` puts it behind ``neotaxis emulate --hc11``
in the simulated light world.

>>> robot = Hc11Robot()
>>> robot.run_until(0.02)
>>> robot.take_output()[:3].hex()
'000281'
"""

from bridge.hc11.board import Board
from bridge.hc11.robot import Hc11Robot
from bridge.hc11.srecord import Image, SRecordError, image_of, load_srecords, parse_srecords

__all__ = ["Board", "Hc11Robot", "Image", "SRecordError", "image_of", "load_srecords", "parse_srecords"]
