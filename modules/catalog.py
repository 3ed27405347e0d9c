"""The module catalog: every ``modules/*.yaml`` of the configuration directories, indexed by ID and by name.

The default catalog merges the shipped module files with the user's (``INVARIANCE_CONFIGS``,
``--configs``; see :mod:`modules.config_paths`): a user file replaces the shipped file of the same
name, other user files join the catalog.
"""
from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path
from typing import Iterable

from .config_paths import config_dirs, list_configs
from .errors import ModuleDefinitionError
from .module import Module, load_module
from .suggestions import did_you_mean


@dataclass(frozen=True)
class Catalog:
    """The hardware modules of the catalog, indexed by ID (``by_id``) and by name (``by_name``)."""

    by_id: dict  # int -> Module
    by_name: dict  # str -> Module

    @classmethod
    def load(cls, directory: str | Path | None = None) -> "Catalog":
        """The module files of `directory`, or (None) of every configuration directory merged
        (:func:`modules.config_paths.config_dirs`)."""
        if directory is None:
            return cls.merged(config_dirs())
        files = sorted(Path(directory).glob("*.yaml"))
        if not files:
            raise ModuleDefinitionError(f"{directory}: no module files (*.yaml) found")
        return cls.from_files(files)

    @classmethod
    def merged(cls, dirs: Iterable[Path]) -> "Catalog":
        """The module files of configuration directories `dirs` (highest priority first): a file
        replaces a lower-priority file of the same name."""
        dirs = list(dirs)
        winners = set(list_configs("modules", dirs=dirs).values())
        # shipped files first, so that a clash (ID or name used twice) names the user's file
        files = [p for d in reversed(dirs) for p in sorted((d / "modules").glob("*.yaml")) if p in winners]
        if not files:
            raise ModuleDefinitionError(f"{' + '.join(str(d / 'modules') for d in dirs)}: "
                                        "no module files (*.yaml) found")
        return cls.from_files(files)

    @classmethod
    def from_files(cls, files: Iterable[str | Path]) -> "Catalog":
        """A catalog of the given module files; IDs and names must be unique."""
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
            try:
                return self.by_id[int(key)]
            except KeyError:
                raise KeyError(f"unknown module ID {int(key):03d} (known: "
                               f"{', '.join(f'{i:03d}' for i in sorted(self.by_id))})") from None
        try:
            return self.by_name[key]
        except KeyError:
            raise KeyError(f"unknown module {key!r}{did_you_mean(key, self.by_name)} "
                           f"(known: {', '.join(sorted(self.by_name))})") from None


@lru_cache(maxsize=8)
def _merged_catalog(dirs: tuple[Path, ...]) -> Catalog:
    return Catalog.merged(dirs)


def default_catalog() -> Catalog:
    """The shipped module files plus the user's (loaded once per set of configuration directories;
    Catalog is immutable)."""
    return _merged_catalog(tuple(config_dirs()))
