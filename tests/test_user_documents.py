"""README.md is a user's guide: it opens with the two commands, stays short, and its examples run.

The user documents (README.md and docs/) name no commits, issues or notes: a reader cannot follow them.
"""

from __future__ import annotations

import re
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]
README = ROOT / "README.md"
USER_DOCUMENTS = [README, *sorted((ROOT / "docs").glob("*.md"))]


def _python_block(after_heading: str) -> str:
    section = README.read_text().split(f"\n{after_heading}\n", 1)[1]
    return section.split("```python\n", 1)[1].split("```", 1)[0]


def test_readme_opens_with_the_two_commands_and_stays_short() -> None:
    lines = README.read_text().splitlines()
    assert len(lines) <= 250, f"README.md has {len(lines)} lines; a user's guide keeps to 250"
    first_block = README.read_text().split("```sh\n", 1)[1].split("```", 1)[0].splitlines()
    assert lines.index("```sh") <= 3, "the two commands come first"
    assert len(first_block) == 2
    assert "neotaxis demo" in first_block[0]
    assert "pytest" in first_block[1]


def test_user_documents_name_no_commits_issues_or_notes() -> None:
    pattern = re.compile(r"\bcommit [0-9a-f]{7}|\bat [0-9a-f]{7}\b|\bissue \d|\bthe note\b|shared/notes")
    found = [
        f"{path.relative_to(ROOT)}:{number}: {line.strip()}"
        for path in USER_DOCUMENTS
        for number, line in enumerate(path.read_text().splitlines(), 1)
        if pattern.search(line)
    ]
    assert not found, "\n".join(found)


def test_user_documents_link_only_to_files_that_exist() -> None:
    missing = [
        f"{path.relative_to(ROOT)} -> {target}"
        for path in USER_DOCUMENTS
        for target in re.findall(r"\]\(([^)#:]+)\)", path.read_text())
        if not (path.parent / target).exists()
    ]
    assert not missing, "\n".join(missing)


def test_the_system_example_decides_for_the_lit_sensor() -> None:
    namespace: dict[str, Any] = {}
    exec(compile(_python_block("### The neotaxis system"), str(README), "exec"), namespace)  # noqa: S102
    decided = [d for d in namespace["decisions"] if d != [-1, -1]]
    assert decided, "robot 0 decides within the example's 12 cycles"
    assert all(d == [1, -1] for d in decided)  # its left sensor; robot 1 saw only the dark


def test_the_sims_example_sees_the_lamp_on_the_left_sensor() -> None:
    namespace: dict[str, Any] = {}
    exec(compile(_python_block("## sims"), str(README), "exec"), namespace)  # noqa: S102
    readings = namespace["world"].sense()
    assert int(readings[0].argmax()) == 1


def test_the_neotorch_example_finds_the_flashing_sensor_most_novel() -> None:
    namespace: dict[str, Any] = {}
    exec(compile(_python_block("## neotorch"), str(README), "exec"), namespace)  # noqa: S102
    assert int(namespace["result"].novelty.argmax()) == 2


def test_the_detector_example_scores_the_wild_reading_high_and_alarms_on_it() -> None:
    namespace: dict[str, Any] = {}
    exec(compile(_python_block("## Novelty detection on your own data"), str(README), "exec"), namespace)  # noqa: S102
    scores = namespace["scores"]
    assert float(scores[500]) > 0.8 > float(scores[400:500].max())
    assert namespace["alarms"].onset.nonzero()[0].tolist() == [500]
