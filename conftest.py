"""pytest's collection: modules whose optional extra is not installed are left out of the doctests."""

from __future__ import annotations

import importlib.util

#: the River adapter imports River (the ``river`` extra)
collect_ignore = [] if importlib.util.find_spec("river") else ["neotorch/river_adapter.py"]
