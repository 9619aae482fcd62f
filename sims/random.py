"""Counter-based random numbers: every draw is a pure function of (world seed, stream, counter, index).

A counter-based generator keeps no state: the random number for a key is a strong integer hash of the
key. The simulator keys every draw by the world's seed, the kind of noise (the *stream*: sensor noise,
wheel noise, sampling jitter), a per-world counter (which sample or step) and an index inside the draw
(which sensor or wheel); a family of scenarios (:mod:`sims.family`) keys its draws by the family's
seed, its own stream, the draw's number and the parameter's. So

* every world has its own streams, and a world in a batch draws exactly, bit for bit, the numbers it
  draws alone: no world's draws depend on the batch size or on other worlds;
* the streams of one world do not interfere: switching wheel noise on leaves the sensor noise as it was;
* a run can be replayed from any point knowing only the counters.

The hash is splitmix64's finaliser (Steele, Lea & Flood, 2014), a bijection of 64-bit integers with
full avalanche::

    z = (z ^ (z >>> 30)) * 0xBF58476D1CE4E5B9
    z = (z ^ (z >>> 27)) * 0x94D049BB133111EB
    z =  z ^ (z >>> 31)

done in wrapping int64 tensor arithmetic (``>>>`` is the logical shift, built from the arithmetic one
and a mask). Each world's stream gets a key ``k = mix(mix(seed * golden) + stream * golden)`` (the
golden-ratio increment ``golden = 0x9E3779B97F4A7C15``), computed once; draw ``(counter, index)`` of
the stream is then ``mix(k + n * golden)`` with ``n = counter * 2**16 + index``: number ``n`` of
splitmix64's own sequence started at ``k``, one hash per number.

From a 64-bit hash the module makes uniform numbers (the top 53 bits) and standard normal numbers
(Box-Muller on the two 32-bit halves).

Example:
    >>> import torch
    >>> key = stream_key(torch.tensor([7, 7, 8]), SENSOR_NOISE)
    >>> z = normal(key, torch.tensor([0, 0, 0]), torch.arange(4))
    >>> z.shape
    torch.Size([3, 4])
    >>> bool(torch.equal(z[0], z[1])), bool(torch.equal(z[0], z[2]))
    (True, False)
"""

from __future__ import annotations

import math

import torch
from torch import Tensor

__all__ = [
    "FAMILY",
    "SAMPLE_JITTER",
    "SENSOR_NOISE",
    "STREAMS",
    "WHEEL_NOISE",
    "hash_draw",
    "normal",
    "splitmix64",
    "stream_key",
    "uniform",
]

#: Stream numbers: each kind of noise draws from its own stream.
SENSOR_NOISE = 1
WHEEL_NOISE = 2
SAMPLE_JITTER = 3
FAMILY = 4
#: stream name -> stream number
STREAMS: dict[str, int] = {
    "sensor": SENSOR_NOISE,
    "wheel": WHEEL_NOISE,
    "jitter": SAMPLE_JITTER,
    "family": FAMILY,
}


def _signed(value: int) -> int:
    """The int64 with the same 64 bits as the unsigned ``value``."""
    value &= (1 << 64) - 1
    return value - (1 << 64) if value >= 1 << 63 else value


_GOLDEN = _signed(0x9E3779B97F4A7C15)
#: ``golden * 2**16`` wrapped: the step between draws, which leave room for ``2**16`` indices each
_GOLDEN_PER_DRAW = _signed(0x9E3779B97F4A7C15 << 16)
_MUL1 = _signed(0xBF58476D1CE4E5B9)
_MUL2 = _signed(0x94D049BB133111EB)
_LOW32 = (1 << 32) - 1


def _shift_right_logical(x: Tensor, bits: int) -> Tensor:
    """``x >>> bits`` on int64 (zeros shifted in), for ``0 < bits < 64``."""
    return (x >> bits) & ((1 << (64 - bits)) - 1)


def splitmix64(x: Tensor) -> Tensor:
    """splitmix64's finaliser of int64 ``x`` (any shape), wrapping arithmetic; a bijection on 64 bits.

    >>> int(splitmix64(torch.tensor([0]))[0])
    0
    >>> hex(int(splitmix64(torch.tensor([1]))[0]) & (2**64 - 1))
    '0x5692161d100b05e5'
    """
    x = (x ^ _shift_right_logical(x, 30)) * _MUL1
    x = (x ^ _shift_right_logical(x, 27)) * _MUL2
    return x ^ _shift_right_logical(x, 31)


def stream_key(seed: Tensor, stream: int) -> Tensor:
    """The key of one stream of each world: ``mix(mix(seed * golden) + stream * golden)``.

    Args:
        seed: ``(B,)`` int64 world seeds (any int64 values).
        stream: the stream number, e.g. :data:`SENSOR_NOISE`.

    Returns:
        ``(B,)`` int64 keys, computed once per world and reused for every draw of the stream.
    """
    if seed.dtype != torch.int64:
        raise TypeError(f"seed must be an int64 tensor, got {seed.dtype}")
    return splitmix64(splitmix64(seed * _GOLDEN) + _signed(stream * _GOLDEN))


def hash_draw(key: Tensor, counter: Tensor, index: Tensor) -> Tensor:
    """64 random bits for each (world, index): ``mix(key + (counter * 2**16 + index) * golden)``.

    Args:
        key: ``(B,)`` int64 stream keys from :func:`stream_key`.
        counter: ``(B,)`` int64 in ``[0, 2**47)``, which draw of the stream (a sample or step number).
        index: ``(N,)`` int64 in ``[0, 2**16)``, the positions inside the draw (e.g. the sensors).

    Returns:
        ``(B, N)`` int64.
    """
    start = key + counter * _GOLDEN_PER_DRAW
    return splitmix64(start.unsqueeze(-1) + index * _GOLDEN)


def uniform(key: Tensor, counter: Tensor, index: Tensor) -> Tensor:
    """``(B, N)`` float64 uniform on ``[0, 1)`` from the top 53 bits of :func:`hash_draw`."""
    bits = _shift_right_logical(hash_draw(key, counter, index), 11)
    return bits.to(torch.float64) * 2.0**-53


def normal(key: Tensor, counter: Tensor, index: Tensor) -> Tensor:
    """``(B, N)`` float64 standard normal numbers by Box-Muller on the two halves of :func:`hash_draw`.

    ``z = sqrt(-2 ln u1) cos(2 pi u2)`` with ``u1 = (high 32 bits + 1) / 2**32`` in ``(0, 1]`` and
    ``u2 = low 32 bits / 2**32``; ``|z|`` is at most about 6.7.
    """
    bits = hash_draw(key, counter, index)
    u1 = (_shift_right_logical(bits, 32) + 1).to(torch.float64) * 2.0**-32
    u2 = (bits & _LOW32).to(torch.float64) * 2.0**-32
    return torch.sqrt(torch.log(u1) * -2.0) * torch.cos(u2 * (2.0 * math.pi))
