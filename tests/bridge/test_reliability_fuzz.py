"""Reliability: the frame decoder and the host link against 10^4 seeded streams of damaged frames and garbage,
checked against an independent decoder written here from ``docs/protocol.md`` alone.

The reference below shares no code with :mod:`bridge.protocol`: its COBS, its CRC, its table of message types and
payload lengths (read from the document's message table) are its own. Every stream is made of frames of both
directions (valid ones, and ones crafted with a correct CRC but an unknown type, a wrong length or a field out of
range), damaged on the way (a bit flipped, a byte lost, a byte added, cut short) and mixed with garbage and
over-long runs, and fed in random pieces. The decoder must accept exactly the frames the reference accepts, count
every drop under the same cause, keep its buffer bounded and never raise; the host link, fed the robot-to-host
streams, must never raise and never let robot time go back.
"""

from __future__ import annotations

import random
from dataclasses import dataclass

from vectors import doc_table

from bridge.protocol import MAX_ENCODED, Direction, FrameDecoder, HostLink, LinkEvent
from bridge.protocol.host_link import Sample

STREAMS = 10_000
SEED = 20_000
VERSION = 1


def crc16(data: bytes) -> int:
    """CRC-16/MCRF4XX bit by bit: init FFFF, reflected polynomial 8408, no final XOR."""
    crc = 0xFFFF
    for byte in data:
        crc ^= byte
        for _ in range(8):
            crc = (crc >> 1) ^ 0x8408 if crc & 1 else crc >> 1
    return crc


def cobs_encode(data: bytes) -> bytes:
    out, block = bytearray(), bytearray()
    for byte in data:
        if byte == 0:
            out += bytes([len(block) + 1]) + block
            block.clear()
        else:
            block.append(byte)
            if len(block) == 254:
                out += b"\xff" + block
                block.clear()
    return bytes(out + bytes([len(block) + 1]) + block)


def cobs_decode(data: bytes) -> bytes | None:
    """The bytes ``data`` (no zero in it) encodes, or ``None`` if a code points past its end."""
    out, at = bytearray(), 0
    while at < len(data):
        code = data[at]
        if at + code > len(data):
            return None
        out += data[at + 1 : at + code]
        at += code
        if code < 255 and at < len(data):
            out.append(0)
    return bytes(out)


def message_table() -> dict[int, tuple[Direction, str, str]]:
    """type -> (direction, name, payload length as written) from the document's table of messages."""
    directions = {d.value: d for d in Direction}
    rows = doc_table("## Messages")
    return {int(kind, 16): (directions[direction], name, length) for kind, name, direction, _, length in rows}


TYPES = message_table()


def payload_fits(kind: int, payload: bytes) -> bool:
    """The document's payload length for ``kind`` and its one field range (a ``HELLO``'s ``sensors``)."""
    _, name, length = TYPES[kind]
    if length == "4 + sensors":
        return 5 <= len(payload) <= 28  # 1 to 24 sensors
    if len(payload) != int(length):
        return False
    return name != "HELLO" or 1 <= payload[3] <= 24


@dataclass
class Reference:
    """What a receiver of ``direction`` makes of a whole stream fed at once (docs/protocol.md, *Frames*)."""

    direction: Direction

    def decode(self, stream: bytes) -> tuple[list[tuple[int, int, bytes]], dict[str, int]]:
        counts = dict.fromkeys(("crc_errors", "framing_errors", "oversize", "unknown_type"), 0)
        accepted = []
        pieces = stream.split(b"\x00")
        for candidate in pieces[1:-1]:  # before the first delimiter: skipped; after the last: not ended yet
            if not candidate:
                continue
            if len(candidate) > MAX_ENCODED:
                counts["oversize"] += 1
                continue
            body = cobs_decode(candidate)
            if body is None or len(body) < 4:
                counts["framing_errors"] += 1
                continue
            content, crc = body[:-2], body[-2] | body[-1] << 8
            if crc16(content + bytes([VERSION])) != crc:
                counts["crc_errors"] += 1
                continue
            kind, seq, payload = content[0], content[1], content[2:]
            if kind not in TYPES or TYPES[kind][0] is not self.direction:
                counts["unknown_type"] += 1
                continue
            if not payload_fits(kind, payload):
                counts["framing_errors"] += 1
                continue
            accepted.append((seq, kind, payload))
        return accepted, counts


def frame(kind: int, seq: int, payload: bytes, version: int = VERSION) -> bytes:
    body = bytes([kind, seq]) + payload
    crc = crc16(body + bytes([version]))
    return b"\x00" + cobs_encode(body + bytes([crc & 0xFF, crc >> 8])) + b"\x00"


def random_payload(rng: random.Random, kind: int) -> bytes:
    _, name, length = TYPES[kind]
    if length == "4 + sensors":
        size = rng.randint(5, 28)
    else:
        size = int(length)
    payload = bytearray(rng.randbytes(size))
    if name == "HELLO":
        payload[3] = rng.randint(1, 24)
    if name == "SENSORS" and rng.random() < 0.5:
        payload[0:2] = rng.randrange(65536).to_bytes(2, "big")
    return bytes(payload)


def random_frame(rng: random.Random, seq: int) -> bytes:
    roll = rng.random()
    kind = rng.choice(list(TYPES))
    if roll < 0.75:
        return frame(kind, seq, random_payload(rng, kind))
    if roll < 0.82:
        return frame(rng.choice([k for k in range(256) if k not in TYPES]), seq, rng.randbytes(rng.randint(0, 28)))
    if roll < 0.9:  # a correct CRC around a payload of the wrong length, or a HELLO with no sensors
        payload = random_payload(rng, kind)
        if TYPES[kind][1] == "HELLO" and rng.random() < 0.5:
            return frame(kind, seq, payload[:3] + b"\x00" + payload[4:])
        return frame(kind, seq, payload[:-1] if payload and rng.random() < 0.5 else payload + b"\x01")
    if roll < 0.95:
        return frame(kind, seq, random_payload(rng, kind), version=2)  # another protocol version
    return b"\x00" + bytes(rng.randint(1, 255) for _ in range(rng.randint(34, 60))) + b"\x00"  # over-long


def damage(rng: random.Random, wire: bytes) -> bytes:
    body = bytearray(wire)
    roll = rng.random()
    if roll < 0.55 or len(body) < 3:
        return bytes(body)
    at = rng.randrange(1, len(body) - 1)
    if roll < 0.7:
        body[at] ^= 1 << rng.randrange(8)
    elif roll < 0.8:
        del body[at]
    elif roll < 0.9:
        body.insert(at, rng.randrange(256))
    else:
        del body[at:]
    return bytes(body)


def random_stream(rng: random.Random) -> bytes:
    stream = bytearray(rng.randbytes(rng.randint(0, 6)))
    for seq in range(rng.randint(1, 12)):
        stream += damage(rng, random_frame(rng, seq))
        if rng.random() < 0.2:
            stream += rng.randbytes(rng.randint(1, 12))
    return bytes(stream + b"\x00")


def pieces(rng: random.Random, stream: bytes) -> list[bytes]:
    cuts = sorted(rng.sample(range(1, len(stream)), min(len(stream) - 1, rng.randint(0, 8))))
    return [stream[a:b] for a, b in zip([0, *cuts], [*cuts, len(stream)], strict=True)]


def test_the_decoder_agrees_with_an_independent_decoder_on_ten_thousand_damaged_streams() -> None:
    rng = random.Random(SEED)
    totals = dict.fromkeys(("streams", "accepted", "crc_errors", "framing_errors", "oversize", "unknown_type"), 0)
    for _ in range(STREAMS):
        stream = random_stream(rng)
        direction = rng.choice(list(Direction))
        expected, counts = Reference(direction).decode(stream)
        decoder = FrameDecoder(direction)
        got = []
        for piece in pieces(rng, stream):
            for f in decoder.feed(piece, now=0.0):
                got.append((f.seq, f.message.TYPE, f.message.payload()))
            assert len(decoder._buffer) <= MAX_ENCODED
        assert got == expected, stream.hex(" ")
        assert {k: getattr(decoder.counters, k) for k in counts} == counts, stream.hex(" ")
        totals["streams"] += 1
        totals["accepted"] += len(got)
        for key, value in counts.items():
            totals[key] += value
    # the streams exercise every path: thousands of frames accepted, and of drops of every kind
    assert totals["streams"] == STREAMS
    assert all(totals[key] > 1000 for key in ("accepted", "crc_errors", "framing_errors", "unknown_type")), totals
    assert totals["oversize"] > 200, totals


def test_the_host_link_never_raises_and_robot_time_never_goes_back_on_damaged_streams() -> None:
    rng = random.Random(SEED + 1)
    for _ in range(STREAMS // 10):
        host = HostLink()
        host.connect(now=0.0)
        now, stamps = 0.0, []
        for _ in range(5):
            for piece in pieces(rng, random_stream(rng)):
                now += rng.random() * 0.1
                events: list[LinkEvent] = host.receive(piece, now) if rng.random() < 0.9 else host.tick(now)
                stamps += [e.robot_ms for e in events if isinstance(e, Sample)]
            if rng.random() < 0.2:
                host.connect(now)  # a reopened port
        assert stamps == sorted(stamps) and len(set(stamps)) == len(stamps)
