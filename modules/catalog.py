"""The module catalog: every ``configs/modules/*.yaml``, indexed by ID and by name."""
from __future__ import annotations

import os
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path

from .errors import ModuleDefinitionError
from .module import Module, load_module

#: Data shipped with the project (an editable install finds it beside the packages);
#: INVARIANCE_CONFIGS points elsewhere.
CONFIG_DIR = Path(os.environ.get("INVARIANCE_CONFIGS", Path(__file__).resolve().parents[1] / "configs"))


@dataclass(frozen=True)
class Catalog:
    by_id: dict  # int -> Module
    by_name: dict  # str -> Module

    @classmethod
    def load(cls, directory: str | Path | None = None) -> "Catalog":
        directory = Path(directory) if directory is not None else CONFIG_DIR / "modules"
        files = sorted(directory.glob("*.yaml"))
        if not files:
            raise ModuleDefinitionError(f"{directory}: no module files (*.yaml) found")
        by_id: dict[int, Module] = {}
        by_name: dict[str, Module] = {}
        for f in files:
            m = load_module(f)
            if m.id in by_id:
                raise ModuleDefinitionError(f"{f}: field 'id': ID {m.id:03d} already used by {by_id[m.id].path}")
            if m.name in by_name:
                raise ModuleDefinitionError(f"{f}: field 'name': {m.name!r} already used by {by_name[m.name].path}")
            by_id[m.id] = m
            by_name[m.name] = m
        return cls(by_id, by_name)

    def __len__(self) -> int:
        return len(self.by_id)

    def get(self, key: int | str) -> Module:
        """A module by ID (int or 3-digit string) or by name; KeyError if unknown."""
        if isinstance(key, int) or (isinstance(key, str) and key.isdigit()):
            return self.by_id[int(key)]
        return self.by_name[key]


@lru_cache(maxsize=4)
def default_catalog() -> Catalog:
    """The shipped catalog (loaded once; Catalog is immutable)."""
    return Catalog.load()
