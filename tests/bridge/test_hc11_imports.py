"""The 68HC11 board model stands alone: no module of ``bridge.hc11`` imports torch or the simulator.

Each module is imported in a fresh interpreter, whose ``sys.modules`` then lists everything the import
pulled in, directly or not.
"""

from __future__ import annotations

import json
import subprocess
import sys

import pytest
from processes import ENV, ROOT

MODULES = sorted(
    "bridge.hc11" + ("" if path.stem == "__init__" else f".{path.stem}")
    for path in (ROOT / "bridge" / "hc11").glob("*.py")
)
FORBIDDEN = ("torch", "sims", "neotorch")
PROBE = (
    "import importlib, json, sys; importlib.import_module(sys.argv[1]); "
    "print(json.dumps(sorted({name.partition('.')[0] for name in sys.modules})))"
)


def test_every_module_of_the_board_model_is_probed() -> None:
    assert {"bridge.hc11", "bridge.hc11.board", "bridge.hc11.robot", "bridge.hc11.sci"} <= set(MODULES)


@pytest.mark.parametrize("module", MODULES)
def test_the_board_model_imports_neither_torch_nor_the_simulator(module: str) -> None:
    result = subprocess.run(
        [sys.executable, "-c", PROBE, module], capture_output=True, text=True, env=ENV, timeout=60, check=False
    )
    assert result.returncode == 0, result.stderr
    loaded = set(json.loads(result.stdout))
    assert module.partition(".")[0] in loaded  # the probe saw the import it made
    assert not loaded & set(FORBIDDEN), f"{module} pulls in {sorted(loaded & set(FORBIDDEN))}"
