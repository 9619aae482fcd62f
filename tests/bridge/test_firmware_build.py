"""The firmware builds from source, reproduces the committed images, and keeps their RAM budgets."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

from bridge.firmware import (
    FIRMWARE_DIR,
    IMAGE,
    ONBOARD_IMAGE,
    ONBOARD_RAM_SYMBOLS,
    ONBOARD_STACK,
    RAM_SYMBOLS,
    STACK,
)
from bridge.firmware.build import EEPROM_SOURCE, IMAGES, ToolchainMissing, build, eeprom_source, missing_tools
from bridge.hc11.srecord import load_srecords
from neotorch.neotaxis.onboard import EEPROM_SIZE, OnboardParams

needs_toolchain = pytest.mark.skipif(
    bool(missing_tools()), reason="binutils-m68hc1x not installed (scripts/setup installs it as root)"
)

EPROM = range(0xD000, 0xFFC0)
VECTORS = range(0xFFC0, 0x10000)
EEPROM = range(0xB600, 0xB800)
SCI_VECTOR, OC4_VECTOR, RESET_VECTOR = 0xFFD6, 0xFFE2, 0xFFFE
#: image -> (RAM it may use, its stack, the RAM symbols the tests use)
BUDGETS = {
    IMAGE.name: (range(0x0100), STACK, RAM_SYMBOLS),
    ONBOARD_IMAGE.name: (range(0x0200), ONBOARD_STACK, ONBOARD_RAM_SYMBOLS),
}


@pytest.fixture(scope="module", params=sorted(IMAGES))
def built(request: pytest.FixtureRequest, tmp_path_factory: pytest.TempPathFactory) -> Path:
    if missing_tools():
        pytest.skip("binutils-m68hc1x not installed")
    return build(tmp_path_factory.mktemp("firmware"), image=request.param)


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
    ram_range, stack, _ = BUDGETS[built.name]
    sections = map_sections((built.parent / IMAGES[built.name].map).read_text())
    ram = [sections[name] for name in (".data", ".bss", ".stack")]
    for section in ram:
        assert section.start in ram_range and section.stop - 1 in ram_range
    # no overlap, in this order, and the stack runs up to the last RAM byte
    assert ram[0].stop <= ram[1].start and ram[1].stop <= ram[2].start
    assert ram[2] == stack and stack.stop == ram_range.stop
    assert sections[".text"].start == EPROM.start and sections[".text"].stop <= EPROM.stop
    assert sections[".vectors"] == VECTORS


@needs_toolchain
def test_ram_symbols_are_where_the_map_puts_them(built: Path) -> None:
    text = (built.parent / IMAGES[built.name].map).read_text()
    pairs = re.findall(r"^\s+0x([0-9a-f]+)\s+(\w+)$", text, re.MULTILINE)
    symbols = {name: int(address, 16) for address, name in pairs}
    expected = BUDGETS[built.name][2]
    assert {name: symbols[name] for name in expected} == expected


@needs_toolchain
def test_building_reproduces_the_committed_image(built: Path) -> None:
    committed_path = FIRMWARE_DIR / built.name
    fresh, committed = load_srecords(built), load_srecords(committed_path)
    assert fresh.data == committed.data
    assert fresh.start == committed.start
    records = [line for line in built.read_text().splitlines() if not line.startswith("S0")]
    assert records == [line for line in committed_path.read_text().splitlines() if not line.startswith("S0")]


@pytest.mark.parametrize("path", [IMAGE, ONBOARD_IMAGE], ids=lambda p: p.name)
def test_committed_image_lies_in_eprom_with_its_vectors(path: Path) -> None:
    image = load_srecords(path)
    assert all(address in EPROM or address in VECTORS or address in EEPROM for address in image.data)
    assert set(VECTORS) <= set(image.data)
    assert image.start == image.word(RESET_VECTOR) == EPROM.start
    for vector in VECTORS[::2]:
        assert image.word(vector) in EPROM
    assert image.word(SCI_VECTOR) != image.start and image.word(OC4_VECTOR) != image.start
    assert sum(address >= EPROM.start for address in image.data) <= 12 * 1024  # the E9's EPROM


def test_onboard_image_carries_the_default_parameter_block_in_the_eeprom() -> None:
    image = load_srecords(ONBOARD_IMAGE)
    block = bytes(image.data[EEPROM.start + i] for i in range(EEPROM_SIZE))
    assert block == OnboardParams.for_network("som").to_eeprom()
    assert not any(address in EEPROM for address in load_srecords(IMAGE).data)
    assert (FIRMWARE_DIR / EEPROM_SOURCE).read_text() == eeprom_source(block)


def test_build_without_toolchain_says_what_to_install(
    monkeypatch: pytest.MonkeyPatch, tmp_path: Path
) -> None:
    monkeypatch.setenv("PATH", str(tmp_path))
    with pytest.raises(ToolchainMissing, match="binutils-m68hc1x"):
        build(tmp_path)
