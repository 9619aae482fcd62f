"""The library does not import the robot brain: no neotorch module outside ``neotorch.neotaxis`` loads it."""

from __future__ import annotations

import json
import pkgutil
import subprocess
import sys
from pathlib import Path

import pytest

import neotorch

ROOT = Path(__file__).resolve().parents[2]

#: run in a fresh interpreter: import every library module, report which neotorch modules got loaded, then ask
#: the package for a brain name (loaded on first use) and report again
PROBE = """
import importlib, json, sys
for name in {modules!r}:
    importlib.import_module(name)
loaded = sorted(m for m in sys.modules if m.startswith("neotorch"))
import neotorch
from neotorch import Neotaxis
from neotorch.neotaxis import Neotaxis as Direct
print(json.dumps({{"loaded": loaded, "same": Neotaxis is Direct}}))
"""


def library_modules() -> list[str]:
    """Every module of the neotorch package itself (the brain's subpackage excluded)."""
    found = [f"neotorch.{m.name}" for m in pkgutil.iter_modules(neotorch.__path__) if m.name != "neotaxis"]
    assert "neotorch.habituation" in found and "neotorch.novelty_filter" in found
    return sorted(found)


def test_no_library_module_imports_the_brain() -> None:
    modules = library_modules()
    result = subprocess.run(
        [sys.executable, "-c", PROBE.format(modules=modules)],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=120,
        check=False,
    )
    assert result.returncode == 0, result.stderr
    report = json.loads(result.stdout)
    assert set(modules) <= set(report["loaded"])
    brain = [m for m in report["loaded"] if m == "neotorch.neotaxis" or m.startswith("neotorch.neotaxis.")]
    assert brain == [], f"importing the library loaded the brain: {brain}"
    assert report["same"]  # the brain's names are still offered by the package, loaded on first use


def test_asking_the_package_for_an_unknown_name_is_an_attribute_error() -> None:
    name = "Hopfield"
    with pytest.raises(AttributeError, match="module 'neotorch' has no attribute 'Hopfield'"):
        getattr(neotorch, name)
