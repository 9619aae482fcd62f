"""Checkpoints of the daemon's learned state: written atomically, read without unpickling code.

A checkpoint holds the neotaxis system's ``state_dict`` (every novelty filter, lag vector and streak:
what the robot has learned) with the settings it was learned under::

    {"format": "neotaxis-checkpoint", "version": 1, "sensors": S, "system": NeotaxisConfig as a dict,
     "state": Neotaxis.state_dict()}

The agent's motion state (turning, holding, their deadlines in robot time) is not in it: a restarted
daemon may meet a robot whose clock restarted, so it begins with the settle period, as on a first start.

An onboard robot's checkpoint (``neotaxis run --onboard``) holds the learned state the robot itself keeps,
the 384 bytes that protocol v2 reads and writes, and the firmware id of the robot it was read from
(:func:`onboard_snapshot`, :func:`load_onboard_checkpoint`, :func:`onboard_state`); it is written and read
the same way. A checkpoint of one kind given where the other is expected is refused, saying which it is.

Writing (:func:`save_checkpoint`) goes to a temporary file beside the target, is flushed and
``fsync``-ed, then renamed over the target (and the folder is ``fsync``-ed): a reader sees the old
checkpoint or the new one, never half of one. :class:`CheckpointWriter` does the writing on a thread
of its own, so the daemon's command path never waits for a disk.

Reading (:func:`load_checkpoint`) checks the CRC-32 of every record in the file (a torch file is a zip
archive) and then uses ``torch.load(weights_only=True)``, which builds tensors and plain containers
only and refuses anything else; before that, an archive with members outside its folder (absolute, or
climbing out with ``..``) or that would inflate to more than :data:`MAX_INFLATED_BYTES` is refused unread. A file that is damaged, not a checkpoint, of another
format version, or learned under settings that change the state's shape (another network, unit
count, lag, sensor count) is refused with a :class:`CheckpointError` that says why.

Restoring (:func:`restore`) checks the values too, against what the modules promise, and refuses a
state that no learning can produce, naming the tensor: every tensor of the system's type, shape and
``dtype`` (a flag is boolean, a counter an integer), every floating value finite, and

==========================  ====================================================================
``efficacy``                in ``[0, y0]`` of its :class:`~neotorch.habituation.Habituation`
``weight`` (prototypes)     within :data:`PROTOTYPE_BOUND` of the input range ``[0, 1]``: in ``[-1, 2]``
``window`` (lag vector)     readings, in ``[0, 1]``
``activity`` (TKM)          in ``[0, 1 / (1 - gamma)]`` (a leaky sum of kernel values in ``(0, 1]``)
``trace`` (TKM)             within ``(1 + PROTOTYPE_BOUND) / (1 - gamma)`` of 0 (a leaky sum of ``x - w``)
``firing`` (GWR)            firing counters, in ``[0, 1]``
``edge_age`` (GWR)          in ``[-1, max_age + 1]`` (``-1``: no edge)
``refused_insertions``      a counter, ``>= 0``
``clock`` (novelty filter)  a counter of steps, ``>= 0`` (recruitment's)
``last_won`` (same)         the step a unit last won, ``>= -1`` (``-1``: never)
==========================  ====================================================================

The state is checked whole before anything is loaded, so a refused checkpoint leaves the system as it was.

Example:
    >>> import tempfile, torch
    >>> from neotorch.neotaxis import Neotaxis, NeotaxisConfig
    >>> system = Neotaxis(1, 4, NeotaxisConfig(network="kmeans"), generator=torch.Generator().manual_seed(0))
    >>> _ = system(torch.full((1, 4), 0.2))
    >>> path = Path(tempfile.mkdtemp()) / "neotaxis.pt"
    >>> save_checkpoint(path, snapshot(system))
    >>> fresh = Neotaxis(1, 4, NeotaxisConfig(network="kmeans"), generator=torch.Generator().manual_seed(1))
    >>> restore(fresh, load_checkpoint(path))
    >>> all(torch.equal(a, b) for a, b in zip(system.state_dict().values(), fresh.state_dict().values())
    ...     if isinstance(a, torch.Tensor))
    True
    >>> restore(Neotaxis(1, 4, NeotaxisConfig(network="som")), load_checkpoint(path))
    Traceback (most recent call last):
    ...
    bridge.checkpoint.CheckpointError: checkpoint learned with network='kmeans', this system has network='som'
"""

from __future__ import annotations

import copy
import glob
import math
import os
import pickle
import threading
import zipfile
import zlib
from pathlib import Path
from typing import Any

import torch
from torch import Tensor

from bridge.protocol.messages import STATE_BYTES
from neotorch.grow_when_required import GrowWhenRequired
from neotorch.habituation import Habituation
from neotorch.lag_vector import LagVector
from neotorch.neotaxis import Neotaxis
from neotorch.novelty_filter import NoveltyFilter
from neotorch.temporal_kohonen_map import TemporalKohonenMap

__all__ = [
    "FORMAT",
    "MAX_INFLATED_BYTES",
    "ONBOARD_FORMAT",
    "PROTOTYPE_BOUND",
    "SHAPE_KEYS",
    "VERSION",
    "CheckpointError",
    "CheckpointWriter",
    "check_state",
    "load_checkpoint",
    "load_onboard_checkpoint",
    "onboard_snapshot",
    "onboard_state",
    "remove_stale_temporaries",
    "restore",
    "save_checkpoint",
    "snapshot",
]

FORMAT = "neotaxis-checkpoint"  #: the ``format`` tag every checkpoint of the host's agent carries
ONBOARD_FORMAT = "neotaxis-onboard-checkpoint"  #: the ``format`` tag of an onboard robot's learned state
#: what each format holds, for the message that refuses one where the other is expected
_FORMATS = {
    FORMAT: "a checkpoint of the host's agent (neotaxis run)",
    ONBOARD_FORMAT: "an onboard robot's learned state (neotaxis run --onboard)",
}
VERSION = 1  #: the layout version; another is refused
#: settings that fix the shapes of the learned state: a checkpoint must agree on each
SHAPE_KEYS = ("network", "units", "lag", "span", "shared_filter")
#: how far outside the input range ``[0, 1]`` a prototype may lie: learning moves prototypes towards the
#: inputs (the TKM's leaky trace can carry one past them, a little); a prototype further out is damage
PROTOTYPE_BOUND = 1.0
#: the most a checkpoint's records may inflate to (a system of four filters with thousands of units is a few
#: megabytes); a larger archive is refused before it is read (an archive that inflates to gigabytes)
MAX_INFLATED_BYTES = 256 << 20


#: what reading a damaged or foreign file raises (zip structure, a compressed record, the unpickler, torch)
_UNREADABLE = (
    OSError,
    RuntimeError,
    EOFError,
    pickle.UnpicklingError,
    zipfile.BadZipFile,
    zlib.error,
    NotImplementedError,
    ValueError,
)


class CheckpointError(ValueError):
    """A checkpoint file that cannot be used: damaged, foreign, or learned under other settings."""


def snapshot(system: Neotaxis) -> dict[str, Any]:
    """A checkpoint of ``system``: a copy of its state (later learning does not change it) and settings."""
    state = {
        key: value.detach().clone() if isinstance(value, Tensor) else copy.deepcopy(value)
        for key, value in system.state_dict().items()
    }
    return {
        "format": FORMAT,
        "version": VERSION,
        "sensors": system.sensors,
        "batch_size": system.batch_size,
        "system": system.config.to_dict(),
        "state": state,
    }


def save_checkpoint(path: str | Path, checkpoint: dict[str, Any]) -> None:
    """Write ``checkpoint`` (from :func:`snapshot`) to ``path`` atomically: temporary file, fsync, rename."""
    target = Path(path)
    temporary = target.with_name(f".{target.name}.{os.getpid()}.{threading.get_ident()}.tmp")
    try:
        with temporary.open("wb") as handle:
            torch.save(checkpoint, handle)
            handle.flush()
            os.fsync(handle.fileno())
        os.replace(temporary, target)
    finally:
        temporary.unlink(missing_ok=True)
    folder = os.open(target.parent, os.O_RDONLY)
    try:
        os.fsync(folder)
    finally:
        os.close(folder)


def remove_stale_temporaries(path: str | Path) -> list[Path]:
    """Delete the temporary files of ``path`` that a killed writer left (its process is gone); the ones deleted.

    :func:`save_checkpoint` writes ``.NAME.PID.THREAD.tmp`` next to the checkpoint and removes it, unless
    the process is killed in between (SIGKILL, power loss).
    """
    target = Path(path)
    removed = []
    for temporary in target.parent.glob(f".{glob.escape(target.name)}.*.*.tmp"):
        pid = temporary.name[len(target.name) + 2 :].split(".")[0]
        if not pid.isdigit() or _alive(int(pid)):
            continue
        temporary.unlink(missing_ok=True)
        removed.append(temporary)
    return removed


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:  # someone else's process
        return True
    return True


def load_checkpoint(path: str | Path) -> dict[str, Any]:
    """Read a checkpoint written by :func:`save_checkpoint`, tensors and plain data only.

    Raises:
        CheckpointError: the file is missing, unreadable, damaged, holds anything but tensors and plain
            data, or is not a neotaxis checkpoint of this version.
    """
    where, data = _read(path, FORMAT)
    for key, kind in (("sensors", int), ("batch_size", int), ("system", dict), ("state", dict)):
        if not isinstance(data.get(key), kind):
            raise CheckpointError(f"{where}: damaged: {key!r} should be {kind.__name__}, got {data.get(key)!r}")
    return data


def onboard_snapshot(state: bytes, *, firmware: int, robot_ms: tuple[int, int], mode: int) -> dict[str, Any]:
    """A checkpoint of an onboard robot's learned state: ``state`` (:data:`~bridge.protocol.messages.STATE_BYTES`
    bytes, read from the robot of firmware id ``firmware`` between robot times ``robot_ms``, in ``mode``: 0 the
    host's, 1 onboard)::

        {"format": "neotaxis-onboard-checkpoint", "version": 1, "firmware": 0x6812, "mode": 1,
         "robot_ms": [first, last], "state": uint8 tensor (384,)}
    """
    if not isinstance(state, bytes) or len(state) != STATE_BYTES:
        raise ValueError(f"onboard_snapshot: expected {STATE_BYTES} bytes of state, got {state!r:.40}")
    return {
        "format": ONBOARD_FORMAT,
        "version": VERSION,
        "firmware": firmware,
        "mode": mode,
        "robot_ms": list(robot_ms),
        "state": torch.tensor(list(state), dtype=torch.uint8),
    }


def load_onboard_checkpoint(path: str | Path) -> dict[str, Any]:
    """Read an onboard robot's checkpoint (:func:`onboard_snapshot`, written by :func:`save_checkpoint`).

    Raises:
        CheckpointError: as :func:`load_checkpoint`, or the state is not 384 bytes, or the firmware id is not
            an integer.
    """
    where, data = _read(path, ONBOARD_FORMAT)
    state = data.get("state")
    if not isinstance(state, Tensor) or state.dtype != torch.uint8 or tuple(state.shape) != (STATE_BYTES,):
        got = f"{state.dtype} {tuple(state.shape)}" if isinstance(state, Tensor) else type(state).__name__
        raise CheckpointError(f"{where}: damaged: 'state' should be {STATE_BYTES} bytes (uint8), got {got}")
    for key in ("firmware", "mode"):
        if type(data.get(key)) is not int:
            raise CheckpointError(f"{where}: damaged: {key!r} should be int, got {data.get(key)!r}")
    return data


def onboard_state(checkpoint: dict[str, Any], firmware: int) -> bytes:
    """The learned state of an onboard checkpoint, for a robot of firmware id ``firmware``.

    Raises:
        CheckpointError: the checkpoint was read from a robot of another firmware (its state's layout is that
            firmware's).
    """
    if checkpoint["firmware"] != firmware:
        raise CheckpointError(
            f"checkpoint read from a robot of firmware {checkpoint['firmware']:#06x}, this robot's is {firmware:#06x}: "
            "the learned state's layout is the firmware's"
        )
    return bytes(checkpoint["state"].tolist())


def _read(path: str | Path, kind: str) -> tuple[str, dict[str, Any]]:
    """``(where, data)``: the checkpoint at ``path`` read and checked to be of format ``kind``, this version.

    Raises:
        CheckpointError: see :func:`load_checkpoint`; also a checkpoint of the other format, saying which it is.
    """
    where = f"checkpoint {str(path)!r}"
    try:
        with zipfile.ZipFile(path) as archive:
            _check_members(where, archive)
            damaged = archive.testzip()  # torch.load itself does not check the records' CRC-32
        data = None if damaged is not None else torch.load(path, map_location="cpu", weights_only=True)
    except FileNotFoundError as error:
        raise CheckpointError(f"{where}: no such file") from error
    except CheckpointError:
        raise
    except _UNREADABLE as error:
        first = str(error).strip().splitlines()[0] if str(error).strip() else type(error).__name__
        raise CheckpointError(f"{where}: damaged or not a checkpoint ({first})") from error
    if damaged is not None:
        raise CheckpointError(f"{where}: damaged: the checksum of {damaged!r} does not match its bytes")
    if isinstance(data, dict) and data.get("format") in _FORMATS and data.get("format") != kind:
        raise CheckpointError(f"{where}: {_FORMATS[data['format']]}, not {_FORMATS[kind]}")
    if not isinstance(data, dict) or data.get("format") != kind:
        raise CheckpointError(f"{where}: not a neotaxis checkpoint (expected format {kind!r})")
    if data.get("version") != VERSION:
        raise CheckpointError(f"{where}: format version {data.get('version')!r}; this daemon reads version {VERSION}")
    return where, data


def _check_members(where: str, archive: zipfile.ZipFile) -> None:
    """Refuse an archive that no checkpoint writer makes: members outside its folder, or too large to read.

    Raises:
        CheckpointError: a member's name is absolute or climbs out of the folder (a file made to be unpacked
            where it should not be), or the records inflate to more than :data:`MAX_INFLATED_BYTES`.
    """
    members = archive.infolist()
    strays = [m.filename for m in members if m.filename.startswith("/") or ".." in m.filename.split("/")]
    if strays:
        raise CheckpointError(f"{where}: not a checkpoint: archive members outside its folder: {strays[:3]}")
    inflated = sum(m.file_size for m in members)
    if inflated > MAX_INFLATED_BYTES:
        raise CheckpointError(
            f"{where}: not a checkpoint: its records inflate to {inflated} bytes, more than the "
            f"{MAX_INFLATED_BYTES} of any system a daemon runs"
        )


def restore(system: Neotaxis, checkpoint: dict[str, Any]) -> None:
    """Load ``checkpoint`` into ``system`` (in place).

    Raises:
        CheckpointError: it was learned by a system of another shape (sensors, robots, or one of
            :data:`SHAPE_KEYS`), or its state is not one this system's modules can hold (:func:`check_state`:
            another type, ``dtype`` or shape, NaN or infinite values, a value out of its range); ``system`` is
            then left as it was.
    """
    for key, ours in (("sensors", system.sensors), ("batch_size", system.batch_size)):
        if checkpoint[key] != ours:
            raise CheckpointError(f"checkpoint learned with {key}={checkpoint[key]!r}, this system has {key}={ours!r}")
    settings = system.config.to_dict()
    for key in SHAPE_KEYS:
        if checkpoint["system"].get(key) != settings[key]:
            raise CheckpointError(
                f"checkpoint learned with {key}={checkpoint['system'].get(key)!r}, this system has {key}={settings[key]!r}"
            )
    check_state(system, checkpoint["state"])
    try:
        system.load_state_dict(checkpoint["state"], strict=True)
    except (RuntimeError, KeyError, TypeError, ValueError) as error:
        raise CheckpointError(f"checkpoint state does not fit this system: {error}") from error


def _promised_range(module: torch.nn.Module, name: str) -> tuple[float, float] | None:
    """The range the module that owns buffer ``name`` keeps it in (``None``: no range, only its type)."""
    if isinstance(module, Habituation) and name == "efficacy":
        return 0.0, module.y0
    if name == "weight":
        return -PROTOTYPE_BOUND, 1.0 + PROTOTYPE_BOUND
    if isinstance(module, LagVector) and name == "window":
        return 0.0, 1.0
    if isinstance(module, TemporalKohonenMap) and name in ("activity", "trace"):
        span = (1.0 if name == "activity" else 1.0 + PROTOTYPE_BOUND) / (1.0 - module.gamma)
        return (0.0 if name == "activity" else -span), span
    if isinstance(module, NoveltyFilter) and name in ("clock", "last_won"):
        return (0.0 if name == "clock" else -1.0), math.inf
    if isinstance(module, GrowWhenRequired):
        return {
            "firing": (0.0, 1.0),
            "edge_age": (-1.0, module.max_age + 1.0),
            "refused_insertions": (0.0, math.inf),
        }.get(name)
    return None


def check_state(system: Neotaxis, state: dict[str, Any]) -> None:
    """Refuse a learned ``state`` that ``system``'s modules could not have produced (see the module docstring).

    Raises:
        CheckpointError: naming the first tensor that is missing, of another type, shape or ``dtype``,
            or holds a value out of its range (NaN and infinities included).
    """
    ours = system.state_dict()
    missing = [name for name in ours if name not in state]
    unknown = [name for name in state if name not in ours]
    if missing or unknown:
        raise CheckpointError(
            f"checkpoint state does not fit this system: missing {missing or 'nothing'}, unknown {unknown or 'nothing'}"
        )
    for name, expected in ours.items():
        value = state[name]
        where = f"checkpoint state {name!r}"
        if not isinstance(expected, Tensor):
            if type(value) is not type(expected) or (
                isinstance(expected, dict) and {k: type(v) for k, v in expected.items()} != {k: type(v) for k, v in value.items()}
            ):
                raise CheckpointError(f"{where}: expected {expected!r}'s layout, got {value!r}: damaged, not restored")
            continue
        if not isinstance(value, Tensor) or value.dtype != expected.dtype or value.shape != expected.shape:
            got = f"{value.dtype} {tuple(value.shape)}" if isinstance(value, Tensor) else type(value).__name__
            raise CheckpointError(
                f"{where}: expected a {expected.dtype} tensor of shape {tuple(expected.shape)}, got {got}: not restored"
            )
        if value.is_floating_point() and not bool(value.isfinite().all()):
            raise CheckpointError(f"{where} holds NaN or infinite values: damaged, not restored")
        owner, _, buffer = name.rpartition(".")
        bounds = _promised_range(system.get_submodule(owner), buffer) if value.numel() else None
        if bounds is not None:
            low, high = bounds
            smallest, largest = float(value.min()), float(value.max())
            if smallest < low or largest > high:
                bad = smallest if smallest < low else largest
                raise CheckpointError(
                    f"{where} holds {bad:g}, outside [{low:g}, {high:g}] where its module keeps it: "
                    "no learning produces it, not restored"
                )


class CheckpointWriter:
    """Writes checkpoints to ``path`` on a thread of its own; :meth:`submit` returns at once.

    Only the newest submitted checkpoint waits to be written (an older one not yet written is
    superseded). :meth:`close` writes what is pending and ends the thread.

    Attributes:
        written: checkpoints written so far.
        errors: writes that failed; ``last_error`` says why (the daemon logs it and carries on).
    """

    def __init__(self, path: str | Path) -> None:
        self.path = Path(path)
        #: temporary files of killed writers found next to the checkpoint and deleted at start
        self.removed = remove_stale_temporaries(self.path)
        self.written = 0
        self.errors = 0
        self.last_error: str | None = None
        self._pending: dict[str, Any] | None = None
        self._closing = False
        self._wake = threading.Condition()
        self._thread = threading.Thread(target=self._work, name="checkpoint-writer", daemon=True)
        self._thread.start()

    def __repr__(self) -> str:
        return f"CheckpointWriter({str(self.path)!r}, written={self.written}, errors={self.errors})"

    def submit(self, checkpoint: dict[str, Any]) -> None:
        """Queue ``checkpoint`` (from :func:`snapshot`) for writing."""
        with self._wake:
            if self._closing:
                raise RuntimeError("CheckpointWriter.submit: the writer is closed")
            self._pending = checkpoint
            self._wake.notify()

    def close(self) -> None:
        """Write what is pending, then stop the thread (waits for it)."""
        with self._wake:
            self._closing = True
            self._wake.notify()
        self._thread.join()

    def _work(self) -> None:
        while True:
            with self._wake:
                while self._pending is None and not self._closing:
                    self._wake.wait()
                checkpoint, self._pending = self._pending, None
                closing = self._closing
            if checkpoint is not None:
                try:
                    save_checkpoint(self.path, checkpoint)
                    self.written += 1
                except OSError as error:
                    self.errors += 1
                    self.last_error = f"{self.path}: {error}"
            if closing and checkpoint is None:
                return
