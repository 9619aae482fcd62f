"""Checkpoints: round trips of the learned state, atomic writes, the writer thread, refusal of bad files."""

from __future__ import annotations

import io
import os
import pickle
import struct
import subprocess
import sys
import threading
import zipfile
from pathlib import Path
from typing import Any

import pytest
import torch

from bridge.checkpoint import (
    CheckpointError,
    CheckpointWriter,
    load_checkpoint,
    restore,
    save_checkpoint,
    snapshot,
)
from neotorch.neotaxis import Neotaxis, NeotaxisConfig


def trained(network: str = "kmeans", seed: int = 0, frames: int = 30) -> Neotaxis:
    system = Neotaxis(1, 4, NeotaxisConfig(network=network), generator=torch.Generator().manual_seed(seed))
    g = torch.Generator().manual_seed(seed + 100)
    for _ in range(frames):
        system(torch.rand(1, 4, generator=g))
    return system


def same_state(a: Neotaxis, b: Neotaxis) -> bool:
    left, right = a.state_dict(), b.state_dict()
    if left.keys() != right.keys():
        return False
    return all(
        torch.equal(x, y) if isinstance(x, torch.Tensor) else x == y for x, y in zip(left.values(), right.values())
    )


@pytest.mark.parametrize("network", ["som", "tkm", "kmeans", "gas"])
def test_round_trip_restores_identical_state_and_behaviour(tmp_path: Path, network: str) -> None:
    system = trained(network)
    path = tmp_path / "state.pt"
    save_checkpoint(path, snapshot(system))
    fresh = Neotaxis(1, 4, NeotaxisConfig(network=network), generator=torch.Generator().manual_seed(99))
    assert not same_state(system, fresh)
    restore(fresh, load_checkpoint(path))
    assert same_state(system, fresh)
    frame = torch.full((1, 4), 0.7)
    a, b = system(frame), fresh(frame)
    assert torch.equal(a.novelty, b.novelty) and torch.equal(a.decision, b.decision)


def test_snapshot_is_a_copy(tmp_path: Path) -> None:
    system = trained()
    taken = snapshot(system)
    before = {k: v.clone() for k, v in taken["state"].items() if isinstance(v, torch.Tensor)}
    for _ in range(5):
        system(torch.full((1, 4), 0.9))
    assert all(torch.equal(taken["state"][k], v) for k, v in before.items())


def test_write_is_atomic_and_leaves_no_temporary_file(tmp_path: Path) -> None:
    path = tmp_path / "state.pt"
    save_checkpoint(path, snapshot(trained(seed=1)))
    first = path.read_bytes()
    save_checkpoint(path, snapshot(trained(seed=2)))
    assert path.read_bytes() != first
    assert sorted(p.name for p in tmp_path.iterdir()) == ["state.pt"]


def test_failed_write_keeps_the_old_checkpoint(tmp_path: Path) -> None:
    path = tmp_path / "state.pt"
    save_checkpoint(path, snapshot(trained()))
    old = path.read_bytes()
    with pytest.raises(TypeError, match="pickle"):
        save_checkpoint(path, {"format": "neotaxis-checkpoint", "bad": threading.Lock()})  # cannot be pickled
    assert path.read_bytes() == old
    assert sorted(p.name for p in tmp_path.iterdir()) == ["state.pt"]


def evil() -> None:  # pragma: no cover - must never run
    raise AssertionError("unpickled code ran")


class Payload:
    def __reduce__(self) -> tuple[Any, ...]:
        return (evil, ())


@pytest.mark.parametrize(
    ("content", "message"),
    [
        (b"", "damaged or not a checkpoint"),
        (b"not a checkpoint at all", "damaged or not a checkpoint"),
        (pickle.dumps(Payload()), "damaged or not a checkpoint"),
    ],
    ids=["empty", "text", "pickled-code"],
)
def test_damaged_and_foreign_bytes_are_refused(tmp_path: Path, content: bytes, message: str) -> None:
    path = tmp_path / "bad.pt"
    path.write_bytes(content)
    with pytest.raises(CheckpointError, match=message):
        load_checkpoint(path)


def test_truncated_and_flipped_files_are_refused(tmp_path: Path) -> None:
    path = tmp_path / "state.pt"
    save_checkpoint(path, snapshot(trained()))
    data = path.read_bytes()
    path.write_bytes(data[: len(data) // 2])
    with pytest.raises(CheckpointError, match="damaged"):
        load_checkpoint(path)
    with zipfile.ZipFile(io.BytesIO(data)) as archive:
        members = archive.infolist()
    for member in members:  # one bit flipped in the middle of each stored record (the tensors among them)
        local = member.header_offset
        name_length, extra_length = struct.unpack("<HH", data[local + 26 : local + 30])
        at = local + 30 + name_length + extra_length + member.file_size // 2
        flipped = bytearray(data)
        flipped[at] ^= 0x08
        path.write_bytes(bytes(flipped))
        with pytest.raises(CheckpointError, match=f"damaged: the checksum of {member.filename!r} does not match"):
            load_checkpoint(path)


def test_code_inside_a_torch_file_is_never_run(tmp_path: Path) -> None:
    path = tmp_path / "evil.pt"
    torch.save({"format": "neotaxis-checkpoint", "payload": Payload()}, path)
    with pytest.raises(CheckpointError, match="damaged or not a checkpoint"):
        load_checkpoint(path)


@pytest.mark.parametrize(
    ("data", "message"),
    [
        ({"weights": torch.zeros(3)}, "not a neotaxis checkpoint"),
        ([1, 2, 3], "not a neotaxis checkpoint"),
        ({"format": "neotaxis-checkpoint", "version": 7}, "format version 7; this daemon reads version 1"),
        ({"format": "neotaxis-checkpoint", "version": 1, "sensors": 4, "batch_size": 1, "system": {}}, "'state'"),
    ],
)
def test_foreign_torch_files_are_refused(tmp_path: Path, data: Any, message: str) -> None:
    path = tmp_path / "foreign.pt"
    torch.save(data, path)
    with pytest.raises(CheckpointError, match=message):
        load_checkpoint(path)


def test_missing_file(tmp_path: Path) -> None:
    with pytest.raises(CheckpointError, match="no such file"):
        load_checkpoint(tmp_path / "none.pt")


def test_other_shapes_are_refused_by_name(tmp_path: Path) -> None:
    path = tmp_path / "state.pt"
    save_checkpoint(path, snapshot(trained("kmeans")))
    checkpoint = load_checkpoint(path)
    with pytest.raises(CheckpointError, match="network='kmeans', this system has network='som'"):
        restore(Neotaxis(1, 4, NeotaxisConfig(network="som")), checkpoint)
    with pytest.raises(CheckpointError, match="units=24, this system has units=8"):  # K-means has 24
        restore(Neotaxis(1, 4, NeotaxisConfig(network="kmeans", units=8)), checkpoint)
    with pytest.raises(CheckpointError, match="sensors=4, this system has sensors=3"):
        restore(Neotaxis(1, 3, NeotaxisConfig(network="kmeans")), checkpoint)
    tampered = {**checkpoint, "state": {k: v for k, v in list(checkpoint["state"].items())[1:]}}
    with pytest.raises(CheckpointError, match="does not fit"):
        restore(Neotaxis(1, 4, NeotaxisConfig(network="kmeans")), tampered)
    # settings that leave the shapes alone may change between runs
    restore(Neotaxis(1, 4, NeotaxisConfig(network="kmeans", threshold=0.3, forgetting=False)), checkpoint)


def test_a_state_with_nan_or_infinite_values_is_refused_and_the_system_left_alone(tmp_path: Path) -> None:
    path = tmp_path / "state.pt"
    save_checkpoint(path, snapshot(trained("kmeans")))
    checkpoint = load_checkpoint(path)
    name = next(k for k, v in checkpoint["state"].items() if k.endswith("efficacy"))
    target = Neotaxis(1, 4, NeotaxisConfig(network="kmeans"))
    before = {k: v.clone() for k, v in target.state_dict().items() if isinstance(v, torch.Tensor)}
    for bad in (float("nan"), float("inf")):
        state = dict(checkpoint["state"])
        state[name] = state[name].clone()
        state[name][0, 0] = bad
        with pytest.raises(CheckpointError, match=f"{name!r} holds NaN or infinite values"):
            restore(target, {**checkpoint, "state": state})
        assert all(torch.equal(v, target.state_dict()[k]) for k, v in before.items())
    restore(target, checkpoint)  # the undamaged one goes in


def test_a_writer_deletes_the_temporaries_that_killed_writers_left_and_only_those(tmp_path: Path) -> None:
    ended = [sys.executable, "-c", "import os; print(os.getpid())"]
    gone = subprocess.run(ended, capture_output=True, text=True, check=True, timeout=30)
    dead = tmp_path / f".state.pt.{int(gone.stdout)}.7.tmp"  # its process has ended
    live = tmp_path / f".state.pt.{os.getpid()}.7.tmp"  # this process: a writer still at work
    other = tmp_path / f".other.pt.{int(gone.stdout)}.7.tmp"  # another checkpoint's
    for path in (dead, live, other):
        path.write_bytes(b"partial")
    writer = CheckpointWriter(tmp_path / "state.pt")
    writer.close()
    assert writer.removed == [dead]
    assert not dead.exists() and live.exists() and other.exists()


def test_writer_thread_writes_the_newest_and_drains_on_close(tmp_path: Path) -> None:
    path = tmp_path / "state.pt"
    writer = CheckpointWriter(path)
    systems = [trained(seed=s) for s in range(3)]
    for system in systems:
        writer.submit(snapshot(system))
    writer.close()
    assert 1 <= writer.written <= 3 and writer.errors == 0
    fresh = Neotaxis(1, 4, NeotaxisConfig(network="kmeans"))
    restore(fresh, load_checkpoint(path))
    assert same_state(fresh, systems[-1])
    with pytest.raises(RuntimeError, match="closed"):
        writer.submit(snapshot(systems[0]))


def test_writer_counts_failures_and_carries_on(tmp_path: Path) -> None:
    writer = CheckpointWriter(tmp_path / "missing-folder" / "state.pt")
    writer.submit(snapshot(trained()))
    writer.close()
    assert writer.errors == 1 and writer.written == 0
    assert writer.last_error is not None and "missing-folder" in writer.last_error
    assert not os.path.exists(tmp_path / "missing-folder")
