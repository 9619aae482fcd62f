"""Build the firmware images from source with the GNU toolchain for the 68HC11.

Two images come from the same sources (:data:`IMAGES`): the host image ``neotaxis.s19`` (the robot's I/O
for a host that decides, protocol v1) and the onboard image ``neotaxis-onboard.s19`` (the whole neotaxis
system on the chip, ``docs/onboard.md``), assembled with ``ONBOARD = 1`` and the onboard sources added.
``python -m bridge.firmware.build`` writes both, with their link maps, next to the sources; :func:`build`
builds one into any folder, which is how the tests check that the committed images are reproducible. The
tools come from the Debian package ``binutils-m68hc1x``.

>>> [tool.removeprefix("m68hc11-") for tool in TOOLS]
['as', 'ld', 'objcopy']
>>> sorted(IMAGES)
['neotaxis-onboard.s19', 'neotaxis.s19']
"""

from __future__ import annotations

import argparse
import shutil
import subprocess
import tempfile
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

from bridge.firmware import FIRMWARE_DIR

#: assembly sources, in link order (main.s first: the reset code starts the EPROM)
SOURCES = (
    "main.s",
    "ram.s",
    "crc16.s",
    "cobs.s",
    "motors.s",
    "counters.s",
    "sci.s",
    "tick.s",
    "receive.s",
    "transmit.s",
)
#: the onboard system's sources, after SOURCES in the onboard image
ONBOARD_SOURCES = ("rng.s", "onboard.s", "filter.s", "tkm.s", "jobs.s", "eeprom.s")
LINKER_SCRIPT = "neotaxis.ld"
IMAGE_NAME = "neotaxis.s19"
MAP_NAME = "neotaxis.map"
TOOLS = ("m68hc11-as", "m68hc11-ld", "m68hc11-objcopy")


@dataclass(frozen=True)
class Target:
    """One firmware image: its sources in link order, linker script, ``ONBOARD`` value and file names."""

    sources: tuple[str, ...]
    linker_script: str
    onboard: int
    image: str
    map: str


#: image file name -> how it is built
IMAGES = {
    IMAGE_NAME: Target(SOURCES, LINKER_SCRIPT, 0, IMAGE_NAME, MAP_NAME),
    "neotaxis-onboard.s19": Target(
        SOURCES + ONBOARD_SOURCES, "onboard.ld", 1, "neotaxis-onboard.s19", "neotaxis-onboard.map"
    ),
}


class ToolchainMissing(RuntimeError):
    """A tool of ``binutils-m68hc1x`` is not on the PATH."""


def missing_tools() -> list[str]:
    """The tools of :data:`TOOLS` not found on the PATH (empty when the toolchain is installed)."""
    return [tool for tool in TOOLS if shutil.which(tool) is None]


def build(out_dir: Path, source_dir: Path = FIRMWARE_DIR, image: str = IMAGE_NAME) -> Path:
    """Assemble, link and convert one firmware image into ``out_dir``; returns the path of the S-record image.

    Args:
        out_dir: folder for the objects, the ELF file, the link map and the S-records (created if needed).
            The image keeps its name, so its header record matches the committed one.
        source_dir: folder holding the sources, ``regs.inc`` and the linker scripts.
        image: which image of :data:`IMAGES` (default the host image).

    Raises:
        ToolchainMissing: a tool is not installed (the message names the Debian package).
        subprocess.CalledProcessError: the assembler or the linker rejected the sources.
    """
    missing = missing_tools()
    if missing:
        raise ToolchainMissing(f"not found on the PATH: {', '.join(missing)}; install binutils-m68hc1x")
    if image not in IMAGES:
        raise ValueError(f"image: expected one of {', '.join(IMAGES)}, got {image!r}")
    target = IMAGES[image]
    out_dir.mkdir(parents=True, exist_ok=True)
    objects = []
    for source in target.sources:
        obj = out_dir / Path(source).with_suffix(".o").name
        lst = obj.with_suffix(".lst")
        _tool(
            "m68hc11-as",
            "-m68hc11",
            f"-a={lst}",
            "-I",
            str(source_dir),
            f"--defsym=ONBOARD={target.onboard}",
            "-o",
            str(obj),
            str(source_dir / source),
            cwd=source_dir,
        )
        objects.append(str(obj))
    elf = (out_dir / target.image).with_suffix(".elf")
    _tool(
        "m68hc11-ld",
        "-T",
        str(source_dir / target.linker_script),
        "-Map",
        str(out_dir / target.map),
        "-o",
        str(elf),
        *objects,
        cwd=out_dir,
    )
    records = out_dir / target.image
    _tool("m68hc11-objcopy", "-O", "srec", elf.name, records.name, cwd=out_dir)
    return records


#: the parameter block's fields, for the comments of ``eeprom.s`` (offsets as in ``regs.inc``)
EEPROM_FIELDS = (
    (0, 2, "magic, layout"),
    (2, 4, "start mode, network"),
    (4, 6, "seed"),
    (6, 11, "lr, radius, vigilance, resolution, threshold"),
    (11, 14, "confirm, span, options"),
    (14, 17, "habituation: target, rate"),
    (17, 20, "recovery: target, rate (four cycles)"),
    (20, 21, "gamma"),
    (21, 23, "warm-up ms"),
    (23, 25, "settle ms"),
    (25, 33, "turn ms per sensor"),
    (33, 35, "turn speed, checksum"),
    (35, 64, "(free)"),
)
EEPROM_SOURCE = "eeprom.s"


def eeprom_source(block: bytes) -> str:
    """The text of ``eeprom.s``: the onboard image's default EEPROM parameter block ``block`` (512 bytes).

    >>> eeprom_source(bytes(512)).splitlines()[7]
    '        .byte 0x00, 0x00    ; magic, layout'
    """
    lines = [
        "; The default parameter block in the EEPROM ($B600-$B7FF): the ring SOM with the project's settings.",
        '; Written by `python -m bridge.firmware.build --eeprom` from OnboardParams.for_network("som")',
        "; (neotorch/onboard.py); docs/onboard.md lists the fields. Program another block to change what the",
        "; chip runs.",
        '        .include "regs.inc"',
        '        .section .eeprom, "a"',
        "ee_block:",
    ]
    for start, stop, name in EEPROM_FIELDS:
        values = ", ".join(f"0x{value:02X}" for value in block[start:stop])
        lines.append(f"        .byte {values}    ; {name}")
    lines.append("; the TKM's kernel, K[d] = round(16383 exp(-0.5 (d/255)^2 / width^2)), d = 0..223")
    words = [int.from_bytes(block[at : at + 2], "big") for at in range(64, len(block), 2)]
    for start in range(0, len(words), 8):
        lines.append("        .word " + ", ".join(str(value) for value in words[start : start + 8]))
    return "\n".join(lines) + "\n"


def _tool(*command: str, cwd: Path) -> None:
    subprocess.run(command, cwd=cwd, check=True, capture_output=True, text=True)


def main(argv: Sequence[str] | None = None) -> int:
    """Rebuild every image of :data:`IMAGES` and its link map in the firmware folder (or ``--out``)."""
    parser = argparse.ArgumentParser(prog="python -m bridge.firmware.build", description=__doc__)
    parser.add_argument("--out", type=Path, default=None, help="output folder (default: the firmware folder)")
    parser.add_argument(
        "--eeprom", action="store_true", help="first rewrite eeprom.s from the onboard system's default settings"
    )
    args = parser.parse_args(argv)
    if args.eeprom:
        from neotorch.neotaxis.onboard import OnboardParams  # torch, only for the parameter block's values

        (FIRMWARE_DIR / EEPROM_SOURCE).write_text(eeprom_source(OnboardParams.for_network("som").to_eeprom()))
    out: Path | None = args.out
    target = out if out is not None else FIRMWARE_DIR
    target.mkdir(parents=True, exist_ok=True)
    for name, spec in IMAGES.items():
        with tempfile.TemporaryDirectory() as work:
            image = build(Path(work), image=name)
            shutil.copyfile(image, target / spec.image)
            shutil.copyfile(image.with_name(spec.map), target / spec.map)
        print(f"wrote {target / spec.image} and {target / spec.map}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
