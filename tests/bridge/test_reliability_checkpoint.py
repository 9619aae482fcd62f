"""Reliability: checkpoints that are damaged, tampered with or malicious are refused, and nothing in them runs.

* Every learned tensor of every network is checked against what its module promises: a value no learning can
  produce (``1e38`` in a prototype, ``-5`` in an efficacy or a counter, a float where a flag belongs) is refused,
  naming the tensor, and the system is left as it was; a state that learning did produce always goes in.
* 400 seeded corruptions of a real checkpoint file (bits flipped, bytes cut, added or zeroed) are each refused
  with a :class:`CheckpointError` or, where they touched nothing that matters, restore the very same state.
* Malicious files (code in pickles of every protocol, globals, archive members that climb out of the folder, a
  pickle and an archive in one file, an archive that inflates past the bound of any checkpoint) are refused, and
  their code never runs.
"""

from __future__ import annotations

import io
import pickle
import random
import zipfile
from collections.abc import Callable
from pathlib import Path
from typing import Any

import pytest
import torch
from test_checkpoint import Payload, same_state, trained

from bridge import checkpoint
from bridge.checkpoint import CheckpointError, load_checkpoint, restore, save_checkpoint, snapshot
from neotorch.neotaxis import Neotaxis, NeotaxisConfig

NETWORKS = ["som", "tkm", "kmeans", "gas", "gwr"]


def fresh(network: str) -> Neotaxis:
    return Neotaxis(1, 4, NeotaxisConfig(network=network), generator=torch.Generator().manual_seed(5))


def refused(network: str, state: dict[str, Any], match: str) -> None:
    """``state`` is refused with ``match`` in the message, and the system it was given to is left as it was."""
    target = fresh(network)
    before = snapshot(target)["state"]
    checkpoint = snapshot(trained(network))
    with pytest.raises(CheckpointError, match=match):
        restore(target, {**checkpoint, "state": state})
    assert all(
        torch.equal(v, target.state_dict()[k]) if isinstance(v, torch.Tensor) else v == target.state_dict()[k]
        for k, v in before.items()
    )


@pytest.mark.parametrize("network", NETWORKS)
def test_a_value_no_learning_produces_is_refused_naming_the_tensor(network: str) -> None:
    state = snapshot(trained(network))["state"]
    tensors = {k: v for k, v in state.items() if isinstance(v, torch.Tensor)}
    for name, value in tensors.items():
        bad = value.clone()
        if value.dtype == torch.bool:  # a flag must stay a flag
            refused(network, {**state, name: value.float()}, f"{name!r}: expected a torch.bool tensor")
            continue
        bad.view(-1)[0] = 1e38 if value.is_floating_point() else -5  # far out of range, or a negative count
        refused(network, {**state, name: bad}, f"{name!r} holds -?[0-9.e+]+, outside")
        if value.is_floating_point():
            bad.view(-1)[0] = -5.0
            refused(network, {**state, name: bad}, f"{name!r} holds -5, outside")
    efficacy = next(k for k in tensors if k.endswith("efficacy"))
    over = tensors[efficacy].clone()
    over[0, 0] = 1.5  # above y0 = 1: no habituation raises an efficacy above its resting level
    refused(network, {**state, efficacy: over}, rf"{efficacy!r} holds 1.5, outside \[0, 1\]")
    refused(network, {**state, efficacy: tensors[efficacy].double()}, "expected a torch.float32 tensor")
    extra = [k for k, v in state.items() if not isinstance(v, torch.Tensor)]
    for name in extra:
        refused(network, {**state, name: {"primed": "yes"}}, f"{name!r}: expected")


@pytest.mark.parametrize("network", NETWORKS)
def test_every_state_learning_produces_goes_in(network: str) -> None:
    system = fresh(network)
    g = torch.Generator().manual_seed(9)
    for k in range(750):  # long runs of the extremes, then noise: the prototypes and traces go where they can
        x = (torch.rand(1, 4, generator=g) > 0.5).float() if k % 500 < 250 else torch.rand(1, 4, generator=g)
        system(x)
        if k % 250 == 249:
            target = fresh(network)
            restore(target, snapshot(system))
            assert same_state(target, system)


def test_four_hundred_corruptions_of_a_checkpoint_are_refused_or_change_nothing(tmp_path: Path) -> None:
    path = tmp_path / "state.pt"
    original = trained("gwr", frames=60)
    save_checkpoint(path, snapshot(original))
    data = path.read_bytes()
    rng = random.Random(4)
    outcomes = {"refused": 0, "same": 0}
    for _ in range(400):
        damaged = bytearray(data)
        kind = rng.randrange(4)
        at = rng.randrange(len(damaged))
        if kind == 0:
            damaged[at] ^= 1 << rng.randrange(8)
        elif kind == 1:
            del damaged[at:]
        elif kind == 2:
            damaged[at:at] = rng.randbytes(rng.randint(1, 16))
        else:
            damaged[at : at + 64] = bytes(len(damaged[at : at + 64]))
        path.write_bytes(bytes(damaged))
        try:
            target = fresh("gwr")
            restore(target, load_checkpoint(path))
        except CheckpointError:
            outcomes["refused"] += 1
            continue
        assert same_state(target, original)  # never a silently different state
        outcomes["same"] += 1
    assert outcomes["refused"] > 300, outcomes


def evil() -> None:  # pragma: no cover - must never run
    raise AssertionError("code in a checkpoint ran")


def zipped(members: dict[str, bytes], compression: int = zipfile.ZIP_STORED) -> bytes:
    out = io.BytesIO()
    with zipfile.ZipFile(out, "w", compression=compression) as archive:
        for name, content in members.items():
            archive.writestr(name, content)
    return out.getvalue()


def torch_file(data: Any) -> bytes:
    out = io.BytesIO()
    torch.save(data, out)
    return out.getvalue()


def the_torch_archive() -> tuple[bytes, dict[str, bytes], str]:
    """A real checkpoint's bytes, its records by name, and the name of its pickle."""
    real = torch_file(snapshot(trained()))
    with zipfile.ZipFile(io.BytesIO(real)) as archive:
        records = {info.filename: archive.read(info) for info in archive.infolist()}
    return real, records, next(name for name in records if name.endswith("data.pkl"))


def inside(change: Callable[[dict[str, bytes], str], dict[str, bytes]]) -> Callable[[], bytes]:
    """A real checkpoint's archive with its records changed by ``change(records, pickle_name)``."""

    def build() -> bytes:
        _, records, name = the_torch_archive()
        return zipped(change(records, name))

    return build


MALICIOUS: dict[str, Callable[[], bytes]] = {
    **{f"code, pickle protocol {p}": lambda p=p: pickle.dumps(Payload(), protocol=p) for p in range(6)},  # type: ignore[misc]
    "a global, protocol 0": lambda: b"cos\nsystem\n(S'echo owned > /tmp/neotaxis-owned'\ntR.",
    "code inside the torch archive": inside(lambda r, name: {**r, name: pickle.dumps(Payload(), protocol=2)}),
    "a member that climbs out of the folder": inside(
        lambda r, name: {**r, name.rsplit("/", 1)[0] + "/../../../../tmp/neotaxis-owned": b"x"}
    ),
    "an absolute member name": inside(lambda r, name: {**r, "/tmp/neotaxis-owned": b"x"}),
    "a pickle and an archive in one file": lambda: pickle.dumps(Payload(), protocol=2) + the_torch_archive()[0],
    "an archive that inflates past the bound": lambda: zipped({"bomb/data.pkl": bytes(4 << 20)}, zipfile.ZIP_DEFLATED),
    "a torch file of another layout": lambda: torch_file({"format": "neotaxis-checkpoint", "version": 1, "state": [1]}),
}


@pytest.mark.parametrize("case", list(MALICIOUS))
def test_malicious_files_are_refused_and_nothing_in_them_runs(
    tmp_path: Path, case: str, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setattr(checkpoint, "MAX_INFLATED_BYTES", 1 << 20)  # (a bomb of 4 MB, not of 300: the same bound)
    path = tmp_path / "evil.pt"
    path.write_bytes(MALICIOUS[case]())
    with pytest.raises(CheckpointError):
        restore(fresh("kmeans"), load_checkpoint(path))
    assert not Path("/tmp/neotaxis-owned").exists()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["evil.pt"]  # nothing was written beside it
