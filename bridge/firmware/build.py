"""Build the firmware image from source with the GNU toolchain for the 68HC11.

``python -m bridge.firmware.build`` assembles every source in :data:`SOURCES`, links them with
``neotaxis.ld`` and writes ``neotaxis.s19`` (and the link map ``neotaxis.map``) next to the sources.
:func:`build` does the same into any folder, which is how the tests check that the committed image is
reproducible. The tools come from the Debian package ``binutils-m68hc1x``.

>>> [tool.removeprefix("m68hc11-") for tool in TOOLS]
['as', 'ld', 'objcopy']
"""

from __future__ import annotations

import argparse
import shutil
import subprocess
import tempfile
from collections.abc import Sequence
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
LINKER_SCRIPT = "neotaxis.ld"
IMAGE_NAME = "neotaxis.s19"
MAP_NAME = "neotaxis.map"
TOOLS = ("m68hc11-as", "m68hc11-ld", "m68hc11-objcopy")


class ToolchainMissing(RuntimeError):
    """A tool of ``binutils-m68hc1x`` is not on the PATH."""


def missing_tools() -> list[str]:
    """The tools of :data:`TOOLS` not found on the PATH (empty when the toolchain is installed)."""
    return [tool for tool in TOOLS if shutil.which(tool) is None]


def build(out_dir: Path, source_dir: Path = FIRMWARE_DIR) -> Path:
    """Assemble, link and convert the firmware into ``out_dir``; returns the path of the S-record image.

    Args:
        out_dir: folder for the objects, ``neotaxis.elf``, ``neotaxis.map`` and ``neotaxis.s19``
            (created if needed). The image keeps its name, so its header record matches the committed one.
        source_dir: folder holding :data:`SOURCES`, ``regs.inc`` and the linker script.

    Raises:
        ToolchainMissing: a tool is not installed (the message names the Debian package).
        subprocess.CalledProcessError: the assembler or the linker rejected the sources.
    """
    missing = missing_tools()
    if missing:
        raise ToolchainMissing(f"not found on the PATH: {', '.join(missing)}; install binutils-m68hc1x")
    out_dir.mkdir(parents=True, exist_ok=True)
    objects = []
    for source in SOURCES:
        obj = out_dir / Path(source).with_suffix(".o").name
        lst = obj.with_suffix(".lst")
        _tool(
            "m68hc11-as",
            "-m68hc11",
            f"-a={lst}",
            "-I",
            str(source_dir),
            "-o",
            str(obj),
            str(source_dir / source),
            cwd=source_dir,
        )
        objects.append(str(obj))
    elf = out_dir / "neotaxis.elf"
    _tool(
        "m68hc11-ld",
        "-T",
        str(source_dir / LINKER_SCRIPT),
        "-Map",
        str(out_dir / MAP_NAME),
        "-o",
        str(elf),
        *objects,
        cwd=out_dir,
    )
    image = out_dir / IMAGE_NAME
    _tool("m68hc11-objcopy", "-O", "srec", elf.name, image.name, cwd=out_dir)
    return image


def _tool(*command: str, cwd: Path) -> None:
    subprocess.run(command, cwd=cwd, check=True, capture_output=True, text=True)


def main(argv: Sequence[str] | None = None) -> int:
    """Rebuild ``neotaxis.s19`` and ``neotaxis.map`` in the firmware folder (or ``--out``)."""
    parser = argparse.ArgumentParser(prog="python -m bridge.firmware.build", description=__doc__)
    parser.add_argument("--out", type=Path, default=None, help="output folder (default: the firmware folder)")
    args = parser.parse_args(argv)
    out: Path | None = args.out
    target = out if out is not None else FIRMWARE_DIR
    target.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory() as work:
        image = build(Path(work))
        shutil.copyfile(image, target / IMAGE_NAME)
        shutil.copyfile(image.with_name(MAP_NAME), target / MAP_NAME)
    print(f"wrote {target / IMAGE_NAME} and {target / MAP_NAME}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
