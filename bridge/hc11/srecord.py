"""Motorola S-record images (``.s19``): the data bytes by address, and the start address.

S1 records carry data at 16-bit addresses, S9 the start address; S0 is a header (objcopy writes the
output file name there) and S5 a record count, both ignored. Every record's checksum is verified.

>>> image = parse_srecords("S00600004844521B\\nS1051000ABCD72\\nS9031000EC\\n")
>>> image.data, hex(image.start)
({4096: 171, 4097: 205}, '0x1000')
"""

from __future__ import annotations

import hashlib
from dataclasses import dataclass
from pathlib import Path


class SRecordError(ValueError):
    """An S-record line that is malformed, or whose checksum does not match."""


@dataclass(frozen=True)
class Image:
    """A memory image: ``data`` maps each address to its byte; ``start`` is the entry point (or None)."""

    data: dict[int, int]
    start: int | None

    def segments(self) -> list[tuple[int, bytes]]:
        """The data as ``(address, bytes)`` runs of consecutive addresses, in address order."""
        runs: list[tuple[int, bytearray]] = []
        for address in sorted(self.data):
            if runs and runs[-1][0] + len(runs[-1][1]) == address:
                runs[-1][1].append(self.data[address])
            else:
                runs.append((address, bytearray([self.data[address]])))
        return [(address, bytes(run)) for address, run in runs]

    def sha256(self) -> str:
        """SHA-256 (hex) of the data bytes in address order: names the firmware independently of the header."""
        return hashlib.sha256(bytes(self.data[a] for a in sorted(self.data))).hexdigest()

    def word(self, address: int) -> int:
        """The big-endian 16-bit word at ``address`` (a vector, for example)."""
        return (self.data[address] << 8) | self.data[address + 1]


def image_of(chunks: dict[int, bytes], start: int | None = None) -> Image:
    """An image from ``{address: bytes}`` chunks (small test programs).

    >>> image_of({0xFFFE: bytes([0xD0, 0x00])}).word(0xFFFE) == 0xD000
    True
    """
    data = {}
    for address, chunk in chunks.items():
        for offset, byte in enumerate(chunk):
            data[(address + offset) & 0xFFFF] = byte
    return Image(data=data, start=start)


def parse_srecords(text: str) -> Image:
    """The image described by S-record ``text`` (S0/S1/S5/S9 records).

    Raises:
        SRecordError: a line that is not an S-record, a bad checksum, an unsupported record type
            (S2/S3/S7/S8: addresses wider than 16 bits), or two records writing the same address.
    """
    data: dict[int, int] = {}
    start: int | None = None
    for number, line in enumerate(text.splitlines(), start=1):
        line = line.strip()
        if not line:
            continue
        if len(line) < 10 or line[0] != "S":
            raise SRecordError(
                f"line {number}: expected an S-record 'S<type><count><address>...', got {line!r}"
            )
        try:
            raw = bytes.fromhex(line[2:])
        except ValueError as error:
            raise SRecordError(f"line {number}: expected hexadecimal digits after {line[:2]!r}") from error
        if raw[0] != len(raw) - 1:
            raise SRecordError(
                f"line {number}: count byte says {raw[0]} bytes, the record has {len(raw) - 1}"
            )
        if (sum(raw) & 0xFF) != 0xFF:
            raise SRecordError(f"line {number}: checksum mismatch")
        kind = line[1]
        address = (raw[1] << 8) | raw[2]
        if kind == "1":
            for offset, byte in enumerate(raw[3:-1]):
                where = (address + offset) & 0xFFFF
                if where in data:
                    raise SRecordError(f"line {number}: address ${where:04X} written twice")
                data[where] = byte
        elif kind == "9":
            start = address
        elif kind not in "05":
            raise SRecordError(f"line {number}: record type S{kind} not supported (valid: S0, S1, S5, S9)")
    return Image(data=data, start=start)


def load_srecords(path: Path) -> Image:
    """The image in the S-record file at ``path``."""
    return parse_srecords(path.read_text(encoding="ascii"))
