"""Version 2: reading and restoring an onboard robot's learned state, sans-I/O.

The onboard firmware's learned state is :data:`~bridge.protocol.messages.STATE_BYTES` (384) bytes
(``docs/protocol.md``, "Version 2"). A :class:`StateTransfer` is the exchange that moves it, as requests
for a :class:`~bridge.protocol.host_link.HostLink` and the link events that answer them:

* :meth:`StateTransfer.read`: 32 ``STATE_REQ`` of 12 bytes each, all queued at once (the link sends them
  one at a time). In onboard mode the robot answers between its cycles, so the state read is a mix of
  consecutive cycles, each 12-byte piece from one; in host mode its filters stand still and the read is
  one state.
* :meth:`StateTransfer.restore`: first the mode in force (``CONFIG`` of the mode with a value out of range,
  :data:`MODE_QUERY`: the robot changes nothing and its ``CONFIG_ACK`` carries the mode), then host mode
  (writes are taken there only), 48 ``STATE_WRITE`` of 8 bytes, and onboard mode again if the robot was in
  it: its filters go on from the state written, after their warm-up.

:meth:`StateTransfer.start` gives the first requests to queue, :meth:`StateTransfer.take` takes every link
event and gives the requests to queue next. Each answer is checked against the request it belongs to
(answers arrive in the order asked: the link waits for each); an answer to anything else is passed over.
A refusal, a request given up (a robot that reset gives up every request in flight) or a wrong answer ends
the transfer with :attr:`StateTransfer.failure` saying what happened; :meth:`StateTransfer.outstanding`
is what it still has queued, for :meth:`HostLink.cancel <bridge.protocol.host_link.HostLink.cancel>`.

>>> from bridge.protocol.host_link import StateReply
>>> from bridge.protocol.messages import State
>>> read = StateTransfer.read()
>>> requests = read.start()
>>> len(requests), requests[1]
(32, StateRequest(offset=12))
>>> for request in requests:
...     _ = read.take(StateReply(State(offset=request.offset, data=bytes([request.offset // 12] * 12))))
>>> read.done, read.data[:3], read.data[-1]
(True, b'\\x00\\x00\\x00', 31)
"""

from __future__ import annotations

import enum

from bridge.protocol.host_link import ConfigDone, Request, RequestFailed, StateReply
from bridge.protocol.messages import (
    STATE_BYTES,
    Config,
    ConfigKey,
    ConfigResult,
    State,
    StateAck,
    StateRequest,
    StateResult,
    StateWrite,
)

__all__ = ["MODE_HOST", "MODE_ONBOARD", "MODE_QUERY", "StateTransfer", "TransferKind"]

MODE_HOST = 0  #: the ``CONFIG`` mode value: the host drives
MODE_ONBOARD = 1  #: the ``CONFIG`` mode value: the robot decides
MODE_QUERY = 0xFFFF  #: a mode out of range: nothing changes, the ``CONFIG_ACK`` carries the mode in force
READ_BYTES = State.DATA_BYTES  #: 12 bytes of the state per ``STATE``
WRITE_BYTES = StateWrite.DATA_BYTES  #: 8 bytes of the state per ``STATE_WRITE``


class TransferKind(enum.Enum):
    """What a :class:`StateTransfer` does."""

    READ = "read"
    RESTORE = "restore"


class StateTransfer:
    """One read or restore of the learned state, as requests and the answers they wait for.

    Use :meth:`read` or :meth:`restore` to make one.

    Attributes:
        kind: read or restore.
        mode: restore: the mode the robot was in, and is left in (0 host, 1 onboard; ``None`` until known).
        failure: why the transfer ended early (``None``: it did not).
    """

    def __init__(self, kind: TransferKind, data: bytes = bytes(STATE_BYTES)) -> None:
        if not isinstance(data, bytes) or len(data) != STATE_BYTES:
            got = f"{len(data)} bytes" if isinstance(data, bytes) else type(data).__name__
            raise ValueError(f"StateTransfer: expected the learned state as {STATE_BYTES} bytes, got {got}")
        self.kind = kind
        self._data = bytearray(data)
        self.mode: int | None = None
        self.failure: str | None = None
        self._waiting: list[Request] = []  # sent or queued, not answered yet, in the order asked
        self._finished = False

    @classmethod
    def read(cls) -> StateTransfer:
        """A read of the whole state."""
        return cls(TransferKind.READ)

    @classmethod
    def restore(cls, data: bytes) -> StateTransfer:
        """A restore of ``data`` (:data:`~bridge.protocol.messages.STATE_BYTES` bytes, from a read)."""
        return cls(TransferKind.RESTORE, bytes(data))

    def __repr__(self) -> str:
        state = "failed" if self.failure else "done" if self.done else f"{len(self._waiting)} answers to come"
        return f"StateTransfer({self.kind.value}, {state})"

    @property
    def data(self) -> bytes:
        """The state: read, as the pieces came (whole when :attr:`done`); restore, the state written."""
        return bytes(self._data)

    @property
    def done(self) -> bool:
        """Every answer came and was right."""
        return self._finished and self.failure is None

    @property
    def finished(self) -> bool:
        """Done or failed: nothing more to send or take."""
        return self._finished

    def start(self) -> list[Request]:
        """The first requests to queue."""
        if self.kind is TransferKind.READ:
            return self._ask([StateRequest(offset) for offset in range(0, STATE_BYTES, READ_BYTES)])
        return self._ask([Config(ConfigKey.MODE, MODE_QUERY)])

    def outstanding(self) -> list[Request]:
        """The requests queued and not answered (after a failure: those to cancel)."""
        return list(self._waiting)

    def take(self, event: object) -> list[Request]:
        """Take one link event (or anything: what is not an answer is passed over); the requests to queue next."""
        if self._finished or not self._waiting:
            return []
        head = self._waiting[0]
        if isinstance(event, RequestFailed):
            if any(event.request is request for request in self._waiting):
                self._fail(f"no answer to {event.request} (given up after {event.attempts} sends)")
            return []
        if isinstance(event, StateReply) and isinstance(head, StateRequest | StateWrite):
            return self._state_answer(head, event.answer)
        if isinstance(event, ConfigDone) and isinstance(head, Config) and event.ack.key == head.key:
            return self._mode_answer(head, event.ack.value, event.ack.result)
        return []  # an answer to something else

    def _state_answer(self, head: StateRequest | StateWrite, answer: State | StateAck) -> list[Request]:
        if answer.offset != head.offset:
            return []
        if isinstance(head, StateRequest):
            if not isinstance(answer, State):
                return self._fail(f"the robot refused to read {READ_BYTES} bytes at {head.offset}: result {answer.result}")
            self._data[head.offset : head.offset + READ_BYTES] = answer.data
        elif not isinstance(answer, StateAck) or answer.result != StateResult.WRITTEN:
            result = answer.result if isinstance(answer, StateAck) else "a STATE"
            return self._fail(
                f"the robot refused the write at {head.offset}: result {result} (1 out of range, 3 its filters run)"
            )
        self._waiting.pop(0)
        if self._waiting:
            return []
        if self.kind is TransferKind.RESTORE and self.mode == MODE_ONBOARD:
            return self._ask([Config(ConfigKey.MODE, MODE_ONBOARD)])
        self._finished = True
        return []

    def _mode_answer(self, head: Config, value: int, result: int) -> list[Request]:
        self._waiting.pop(0)
        if head.value == MODE_QUERY:
            if result != ConfigResult.OUT_OF_RANGE or value not in (MODE_HOST, MODE_ONBOARD):
                return self._fail(f"the robot's answer to the mode query: value {value}, result {result}")
            self.mode = value
            writes = [
                StateWrite(offset, bytes(self._data[offset : offset + WRITE_BYTES]))
                for offset in range(0, STATE_BYTES, WRITE_BYTES)
            ]
            return self._ask([Config(ConfigKey.MODE, MODE_HOST), *writes])
        if result != ConfigResult.APPLIED or value != head.value:
            return self._fail(f"the robot refused mode {head.value}: value {value}, result {result}")
        if not self._waiting:
            self._finished = True
        return []

    def _ask(self, requests: list[Request]) -> list[Request]:
        self._waiting += requests
        return requests

    def _fail(self, why: str) -> list[Request]:
        self.failure = why
        self._finished = True
        return []
