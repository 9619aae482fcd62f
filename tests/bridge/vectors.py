"""The protocol's test vectors, read from the tables of ``docs/protocol.md`` (the document is the source).

Shared by the codec tests and the firmware tests: both must accept and drop exactly these frames.
"""

from __future__ import annotations

import ast
from pathlib import Path

from bridge import protocol
from bridge.protocol import Direction, Message

DOC = Path(__file__).resolve().parents[2] / "docs" / "protocol.md"
DIRECTIONS = {d.value: d for d in Direction}


def doc_table(heading: str) -> list[list[str]]:
    """The rows of the first table under ``heading`` in the protocol document, cells stripped of backticks."""
    text = DOC.read_text(encoding="utf-8")
    section = text[text.index(heading) :]
    rows = []
    for line in section.splitlines()[1:]:
        if line.startswith("#"):
            break
        if line.startswith("|") and not line.startswith("| ---"):
            rows.append([cell.strip().strip("`") for cell in line.strip().strip("|").split(" | ")])
    return rows[1:]


def parse_message(text: str) -> Message:
    """A message from its constructor text, ``Name(field=literal, ...)``, without ``eval``."""
    call = ast.parse(text, mode="eval").body
    if not isinstance(call, ast.Call) or not isinstance(call.func, ast.Name) or call.args:
        raise ValueError(f"expected Name(field=value, ...), got {text!r}")
    cls = getattr(protocol, call.func.id)
    message: Message = cls(**{str(kw.arg): ast.literal_eval(kw.value) for kw in call.keywords})
    return message


#: (message, seq, wire) of every frame a receiver accepts, and the message's text as the test id
ACCEPTED = [
    (parse_message(m), int(seq), bytes.fromhex(wire))
    for m, seq, wire in doc_table("### Frames a receiver accepts")
]
ACCEPTED_IDS = [m for m, _, _ in doc_table("### Frames a receiver accepts")]
#: (case, direction, wire, counter) of every frame a receiver drops, and the counter it raises
DROPPED = [
    (case, DIRECTIONS[d], bytes.fromhex(wire), counter)
    for case, d, wire, counter in doc_table("### Frames a receiver drops")
]
#: (case, events, results) of every row of the robot time table, events and results as lists of words
ROBOT_TIME = [(case, events.split(), results.split()) for case, events, results in doc_table("### Robot time on the host")]
#: (message, seq, wire) of every version 2 frame a receiver of version 2 accepts, and the message's text
V2_ACCEPTED = [
    (parse_message(m), int(seq), bytes.fromhex(wire))
    for m, seq, wire in doc_table("### Frames a version 2 receiver accepts")
]
V2_ACCEPTED_IDS = [m for m, _, _ in doc_table("### Frames a version 2 receiver accepts")]
