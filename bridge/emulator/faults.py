"""Seeded fault injection for the emulated serial line: dropped bytes, flipped bits, garbage, disconnects.

A ``--faults`` spec is a comma-separated list of ``name=value``:

==============  =================================================================
``drop=P``      each byte is lost with probability ``P``
``flip=P``      each byte has one random bit flipped with probability ``P``
``garbage=P``   after each byte, with probability ``P``, a burst of 1 to 8 random bytes
``disconnect=N``  the emulator closes and reopens its end every ``N`` seconds of robot time
``reset=N``     the robot resets every ``N`` seconds of robot time: powered off and on, its clock and
                counters start again from 0 and it sends its power-on ``HELLO``; at the instant of a
                disconnect (``disconnect=N,reset=N``) it resets while unplugged, and its ``HELLO`` is
                lost on the closed line
==============  =================================================================

>>> spec = FaultSpec.parse("drop=0.02,flip=0.01,garbage=0.01,disconnect=30")
>>> spec
FaultSpec(drop=0.02, flip=0.01, garbage=0.01, disconnect=30.0, reset=None)
>>> injector = FaultInjector(FaultSpec(flip=1.0), seed=1)
>>> injector.corrupt(bytes(4)) != bytes(4), injector.counts["flip"]
(True, 4)
>>> FaultSpec.parse("drip=0.1")
Traceback (most recent call last):
...
ValueError: --faults: unknown fault 'drip'; valid faults: drop, flip, garbage, disconnect, reset
"""

from __future__ import annotations

import dataclasses
import math
import random
from dataclasses import dataclass

__all__ = ["FaultInjector", "FaultSpec"]

_MAX_BURST = 8


@dataclass(frozen=True)
class FaultSpec:
    """Fault rates: per-byte probabilities, and the disconnect and reset intervals in robot seconds (``None``: never)."""

    drop: float = 0.0
    flip: float = 0.0
    garbage: float = 0.0
    disconnect: float | None = None
    reset: float | None = None

    def __post_init__(self) -> None:
        for name in ("drop", "flip", "garbage"):
            value = getattr(self, name)
            if not 0.0 <= value <= 1.0:
                raise ValueError(f"--faults: {name} is a probability in [0, 1], got {value}")
        for name in ("disconnect", "reset"):
            value = getattr(self, name)
            if value is not None and not 0 < value < math.inf:
                raise ValueError(f"--faults: {name} is a positive number of seconds, got {value}")

    @classmethod
    def parse(cls, text: str) -> FaultSpec:
        """The spec written as ``name=value,...`` (empty: no faults).

        Raises:
            ValueError: an unknown name, one given twice, a value that is not a number, or one out of range.
        """
        valid = [field.name for field in dataclasses.fields(cls)]
        values: dict[str, float] = {}
        items: dict[str, str] = {}
        for item in filter(None, (part.strip() for part in text.split(","))):
            name, sep, value = item.partition("=")
            name = name.strip()
            if name not in valid:
                raise ValueError(f"--faults: unknown fault {name!r}; valid faults: {', '.join(valid)}")
            if name in items:
                raise ValueError(f"--faults: {name} given twice: {items[name]!r} and {item!r}")
            items[name] = item
            try:
                if not sep:
                    raise ValueError(item)
                values[name] = float(value)
            except ValueError:
                raise ValueError(f"--faults: expected {name}=NUMBER, got {item!r}") from None
        return cls(**values)

    @property
    def corrupts(self) -> bool:
        """Whether any byte-level fault is on."""
        return bool(self.drop or self.flip or self.garbage)


class FaultInjector:
    """Applies a :class:`FaultSpec`'s byte faults to one direction of the line, from its own seed.

    Attributes:
        counts: faults injected so far: ``drop``, ``flip``, ``garbage`` (bursts).
    """

    def __init__(self, spec: FaultSpec, seed: int) -> None:
        self.spec = spec
        self._random = random.Random(seed)
        self.counts = {"drop": 0, "flip": 0, "garbage": 0}

    def corrupt(self, data: bytes) -> bytes:
        """``data`` as it arrives after the line's faults."""
        if not self.spec.corrupts:
            return data
        rng = self._random
        out = bytearray()
        for byte in data:
            if rng.random() < self.spec.drop:
                self.counts["drop"] += 1
                continue
            if rng.random() < self.spec.flip:
                byte ^= 1 << rng.randrange(8)
                self.counts["flip"] += 1
            out.append(byte)
            if rng.random() < self.spec.garbage:
                out += rng.randbytes(rng.randint(1, _MAX_BURST))
                self.counts["garbage"] += 1
        return bytes(out)
