"""CRC-16/MCRF4XX: the frame check of protocol v1 (as in MAVLink and the Microchip MCRF4xx tags).

Initial value ``FFFF``, polynomial ``1021`` reflected (``8408``), input and output reflected, no
final XOR. Computed bit by bit with no table, as the 68HC11 firmware does:

    crc ^= byte
    repeat 8 times:  crc = (crc >> 1) ^ 8408  if crc & 1  else  crc >> 1

>>> hex(crc16_mcrf4xx(b"123456789"))
'0x6f91'
"""

from __future__ import annotations

__all__ = ["CRC_INITIAL", "crc16_mcrf4xx"]

CRC_INITIAL = 0xFFFF
_POLY_REFLECTED = 0x8408


def crc16_mcrf4xx(data: bytes, crc: int = CRC_INITIAL) -> int:
    """The CRC-16/MCRF4XX of ``data``, continuing from ``crc`` (to checksum data in pieces)."""
    for byte in data:
        crc ^= byte
        for _ in range(8):
            crc = (crc >> 1) ^ _POLY_REFLECTED if crc & 1 else crc >> 1
    return crc
