"""The 68HC11 reference firmware: assembly sources, linker script, and the committed S-record image.

:data:`IMAGE` is the built image (``neotaxis.s19``), usable without the toolchain; :mod:`.build` rebuilds
it from source with GNU binutils for the 68HC11 (``README.md`` in this folder has the memory map and pins).

>>> IMAGE.name
'neotaxis.s19'
"""

from pathlib import Path

#: the folder holding the sources, the linker script and the image
FIRMWARE_DIR = Path(__file__).resolve().parent
#: the committed S-record image of the firmware
IMAGE = FIRMWARE_DIR / "neotaxis.s19"
#: RAM addresses of the ``.stack`` section (``neotaxis.ld``; checked against the link map by the tests)
STACK = range(0x00D0, 0x0100)
#: RAM addresses of the variables the tests read and set on the emulated board (``ram.s``; checked against
#: the link map by the tests)
RAM_SYMBOLS = {"wdog_ms": 0x0002, "ms": 0x0004, "last_cmd_ms": 0x000E, "flags": 0x0010}

__all__ = ["FIRMWARE_DIR", "IMAGE", "RAM_SYMBOLS", "STACK"]
