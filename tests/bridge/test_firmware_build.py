"""The firmware builds from source, reproduces the committed image, and keeps its RAM budget."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

from bridge.firmware import IMAGE, RAM_SYMBOLS, STACK
from bridge.firmware.build import MAP_NAME, ToolchainMissing, build, missing_tools
from bridge.hc11.srecord import load_srecords

needs_toolchain = pytest.mark.skipif(
    bool(missing_tools()), reason="binutils-m68hc1x not installed (scripts/setup installs it as root)"
)

EPROM = range(0xD000, 0xFFC0)
VECTORS = range(0xFFC0, 0x10000)
RAM = range(0x0100)
SCI_VECTOR, OC4_VECTOR, RESET_VECTOR = 0xFFD6, 0xFFE2, 0xFFFE


@pytest.fixture(scope="module")
def built(tmp_path_factory: pytest.TempPathFactory) -> Path:
    if missing_tools():
        pytest.skip("binutils-m68hc1x not installed")
    return build(tmp_path_factory.mktemp("firmware"))


def map_sections(map_text: str) -> dict[str, range]:
    """Output sections of a GNU ld map: name -> address range."""
    sections = {}
    for name, address, size in re.findall(
        r"^(\.\w+)\s+0x([0-9a-f]+)\s+0x([0-9a-f]+)", map_text, re.MULTILINE
    ):
        sections[name] = range(int(address, 16), int(address, 16) + int(size, 16))
    return sections


@needs_toolchain
def test_ram_budget_holds_in_the_map(built: Path) -> None:
    sections = map_sections((built.parent / MAP_NAME).read_text())
    ram = [sections[name] for name in (".data", ".bss", ".stack")]
    for section in ram:
        assert section.start in RAM and section.stop - 1 in RAM
    # no overlap, in this order, and the stack runs up to the last RAM byte
    assert ram[0].stop <= ram[1].start and ram[1].stop <= ram[2].start
    assert ram[2] == STACK and STACK.stop == RAM.stop
    assert sections[".text"].start == EPROM.start and sections[".text"].stop <= EPROM.stop
    assert sections[".vectors"] == VECTORS


@needs_toolchain
def test_ram_symbols_are_where_the_map_puts_them(built: Path) -> None:
    text = (built.parent / MAP_NAME).read_text()
    pairs = re.findall(r"^\s+0x([0-9a-f]+)\s+(\w+)$", text, re.MULTILINE)
    symbols = {name: int(address, 16) for address, name in pairs}
    assert {name: symbols[name] for name in RAM_SYMBOLS} == RAM_SYMBOLS


@needs_toolchain
def test_building_reproduces_the_committed_image(built: Path) -> None:
    fresh, committed = load_srecords(built), load_srecords(IMAGE)
    assert fresh.data == committed.data
    assert fresh.start == committed.start
    records = [line for line in built.read_text().splitlines() if not line.startswith("S0")]
    assert records == [line for line in IMAGE.read_text().splitlines() if not line.startswith("S0")]


def test_committed_image_lies_in_eprom_with_its_vectors() -> None:
    image = load_srecords(IMAGE)
    assert all(address in EPROM or address in VECTORS for address in image.data)
    assert set(VECTORS) <= set(image.data)
    assert image.start == image.word(RESET_VECTOR) == EPROM.start
    for vector in VECTORS[::2]:
        assert image.word(vector) in EPROM
    assert image.word(SCI_VECTOR) != image.start and image.word(OC4_VECTOR) != image.start


def test_build_without_toolchain_says_what_to_install(
    monkeypatch: pytest.MonkeyPatch, tmp_path: Path
) -> None:
    monkeypatch.setenv("PATH", str(tmp_path))
    with pytest.raises(ToolchainMissing, match="binutils-m68hc1x"):
        build(tmp_path)
