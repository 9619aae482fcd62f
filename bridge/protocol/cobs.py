"""Consistent overhead byte stuffing (COBS): a reversible encoding of any bytes without ``00``.

Encoding splits the data at every ``00`` (and appends one virtual ``00`` at the end); each
piece of up to 254 non-zero bytes is sent after a *code* byte, one more than its length.
A code of ``FF`` marks a full 254-byte piece that is not followed by a zero. The result is one
byte longer than the data for every 254 bytes started, and holds no ``00``, so ``00`` can
delimit frames: a receiver resynchronises at the next ``00`` after any damage.

>>> encode(bytes([0x11, 0x00, 0x22])).hex(" ")
'02 11 02 22'
>>> decode(bytes.fromhex("02 11 02 22")).hex(" ")
'11 00 22'
"""

from __future__ import annotations

__all__ = ["CobsError", "decode", "encode", "encoded_size"]

_MAX_RUN = 254


class CobsError(ValueError):
    """The bytes are not a valid COBS encoding."""


def encoded_size(size: int) -> int:
    """The largest COBS encoding of ``size`` data bytes: ``size + 1 + size // 254``."""
    return size + 1 + size // _MAX_RUN


def encode(data: bytes) -> bytes:
    """The COBS encoding of ``data``, with no ``00`` in it (and no delimiters)."""
    out = bytearray()
    run = bytearray()
    for byte in data:
        if byte == 0:
            out.append(len(run) + 1)
            out += run
            run.clear()
        else:
            run.append(byte)
            if len(run) == _MAX_RUN:
                out.append(0xFF)
                out += run
                run.clear()
    out.append(len(run) + 1)
    out += run
    return bytes(out)


def decode(encoded: bytes) -> bytes:
    """The data whose COBS encoding is ``encoded``.

    Raises:
        CobsError: ``encoded`` is empty, holds a ``00``, or a code points past its end.
    """
    if not encoded:
        raise CobsError("expected at least one COBS code byte, got none")
    out = bytearray()
    index = 0
    while index < len(encoded):
        code = encoded[index]
        if code == 0:
            raise CobsError(f"expected no 00 inside a COBS encoding, got one at offset {index}")
        end = index + code
        if end > len(encoded):
            raise CobsError(
                f"COBS code {code:#04x} at offset {index} needs {code - 1} bytes, only "
                f"{len(encoded) - index - 1} follow"
            )
        run = encoded[index + 1 : end]
        if 0 in run:
            raise CobsError(f"expected no 00 inside a COBS encoding, got one after offset {index}")
        out += run
        if code != 0xFF and end < len(encoded):
            out.append(0)
        index = end
    return bytes(out)
