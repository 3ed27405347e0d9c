"""The scripts of tools/ as modules for the tests (they import each other by name, as when run)."""
from __future__ import annotations

import importlib
import sys
from pathlib import Path

TOOLS = Path(__file__).resolve().parents[1] / "tools"


def load_tool(name: str):
    """tools/<name>.py imported as the module ``name`` (tools/ on sys.path, as for ``python tools/<name>.py``)."""
    if str(TOOLS) not in sys.path:
        sys.path.insert(0, str(TOOLS))
    return importlib.import_module(name)
