"""The counter-based generator: the hash against a reference, ranges, statistics, independence of keys."""

from __future__ import annotations

import pytest
import torch

from sims import random

MASK = (1 << 64) - 1


def reference_mix(z: int) -> int:
    """splitmix64's finaliser on Python integers (unsigned 64-bit)."""
    z = ((z ^ (z >> 30)) * 0xBF58476D1CE4E5B9) & MASK
    z = ((z ^ (z >> 27)) * 0x94D049BB133111EB) & MASK
    return z ^ (z >> 31)


def test_splitmix64_matches_reference_on_all_bit_patterns() -> None:
    generator = torch.Generator().manual_seed(5)
    x = torch.randint(-(2**63), 2**63 - 1, (2000,), generator=generator, dtype=torch.int64)
    x[:4] = torch.tensor([0, -1, 2**63 - 1, -(2**63)])
    got = random.splitmix64(x)
    assert all(reference_mix(int(a) & MASK) == int(b) & MASK for a, b in zip(x, got, strict=True))


def test_a_draw_is_a_number_of_splitmix64s_sequence() -> None:
    golden = 0x9E3779B97F4A7C15
    key = random.stream_key(torch.tensor([12345]), random.WHEEL_NOISE)
    got = random.hash_draw(key, torch.tensor([7]), torch.tensor([0, 1, 5]))[0]
    start = int(key[0]) & MASK
    expected = [reference_mix((start + (7 * 2**16 + i) * golden) & MASK) for i in (0, 1, 5)]
    assert [int(v) & MASK for v in got] == expected


def test_draws_are_pure_functions_of_their_keys() -> None:
    keys = random.stream_key(torch.tensor([1, 2, 1]), random.SENSOR_NOISE)
    counter = torch.tensor([10, 10, 10])
    first = random.normal(keys, counter, torch.arange(4))
    assert torch.equal(first, random.normal(keys, counter, torch.arange(4)))
    assert torch.equal(first[0], first[2]) and not torch.equal(first[0], first[1])
    assert not torch.equal(first, random.normal(keys, counter + 1, torch.arange(4)))
    other_stream = random.stream_key(torch.tensor([1, 2, 1]), random.WHEEL_NOISE)
    assert not torch.equal(first, random.normal(other_stream, counter, torch.arange(4)))
    # one index alone draws what it draws among others
    assert torch.equal(random.normal(keys, counter, torch.tensor([2]))[:, 0], first[:, 2])


def test_uniform_and_normal_statistics() -> None:
    keys = random.stream_key(torch.arange(500), random.SAMPLE_JITTER)
    counter = torch.zeros(500, dtype=torch.int64)
    u = random.uniform(keys, counter, torch.arange(100))
    assert float(u.min()) >= 0.0 and float(u.max()) < 1.0
    assert abs(float(u.mean()) - 0.5) < 0.01
    z = random.normal(keys, counter, torch.arange(100))
    assert abs(float(z.mean())) < 0.01 and abs(float(z.std()) - 1.0) < 0.01
    assert abs(float((z > 1.96).double().mean()) - 0.025) < 0.003
    # neighbouring seeds and counters are uncorrelated
    next_counter = random.normal(keys, counter + 1, torch.arange(100))
    assert abs(float((z * next_counter).mean())) < 0.01
    assert abs(float((z[1:] * z[:-1]).mean())) < 0.01


def test_stream_key_wants_integers() -> None:
    with pytest.raises(TypeError, match="int64"):
        random.stream_key(torch.tensor([1.0]), random.SENSOR_NOISE)
