"""The usage example in README.md's neotorch section runs, and says what it claims."""

from __future__ import annotations

from pathlib import Path
from typing import Any

README = Path(__file__).resolve().parents[2] / "README.md"


def test_readme_neotorch_example_runs() -> None:
    section = README.read_text().split("\n## neotorch\n", 1)[1]
    example = section.split("```python\n", 1)[1].split("```", 1)[0]
    namespace: dict[str, Any] = {}
    exec(compile(example, str(README), "exec"), namespace)  # noqa: S102  (our own README, on purpose)
    novelty = namespace["result"].novelty
    assert int(novelty.argmax()) == 2  # the flashing light's sensor is the most novel
