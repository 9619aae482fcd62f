"""The 68HC11 reference firmware: assembly sources, linker scripts, and the committed S-record images.

:data:`IMAGE` is the host image (``neotaxis.s19``: the robot's I/O, the host decides), :data:`ONBOARD_IMAGE`
the onboard image (``neotaxis-onboard.s19``: the whole neotaxis system on the chip, ``docs/onboard.md``),
both usable without the toolchain; :mod:`.build` rebuilds them from the same sources with GNU binutils for
the 68HC11 (``README.md`` in this folder has the memory maps and pins).

>>> IMAGE.name, ONBOARD_IMAGE.name
('neotaxis.s19', 'neotaxis-onboard.s19')
"""

from pathlib import Path

#: the folder holding the sources, the linker script and the image
FIRMWARE_DIR = Path(__file__).resolve().parent
#: the committed S-record image of the firmware
IMAGE = FIRMWARE_DIR / "neotaxis.s19"
#: the committed S-record image of the onboard firmware
ONBOARD_IMAGE = FIRMWARE_DIR / "neotaxis-onboard.s19"
#: RAM addresses of the ``.stack`` section (``neotaxis.ld``; checked against the link map by the tests)
STACK = range(0x00D0, 0x0100)
#: the onboard image's (``onboard.ld``): the top of the E9's 512 bytes
ONBOARD_STACK = range(0x01E8, 0x0200)
#: RAM addresses of the variables the tests read and set on the emulated board (``ram.s``; checked against
#: the link map by the tests)
RAM_SYMBOLS = {"wdog_ms": 0x0002, "ms": 0x0004, "last_cmd_ms": 0x000E, "flags": 0x0010}
#: the onboard image's: the link's as above, and the onboard system's state (the bit-exact tests read it)
ONBOARD_RAM_SYMBOLS = RAM_SYMBOLS | {
    "pending": 0x0011,
    "omode": 0x0054,
    "link_ver": 0x0055,
    "until": 0x0056,
    "state": 0x0068,
    "decision": 0x0068,
    "rng": 0x0069,
    "phase": 0x006B,
    "lag": 0x006C,
    "nov": 0x0084,
    "win": 0x0088,
    "recent": 0x008C,
    "age": 0x0094,
    "recs": 0x0098,
}

__all__ = ["FIRMWARE_DIR", "IMAGE", "ONBOARD_IMAGE", "ONBOARD_RAM_SYMBOLS", "ONBOARD_STACK", "RAM_SYMBOLS", "STACK"]
