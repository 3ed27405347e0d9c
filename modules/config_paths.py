"""Where configuration files come from: the shipped data plus the user's own directories.

A configuration directory has the layout of the shipped one::

    DIR/modules/<Name>.yaml        module files (the catalog)
    DIR/robots/<name>.yaml         named robots
    DIR/experiments/<name>.yaml    experiments (``invariance run NAME``)
    DIR/regression/baseline.json   regression baseline (``invariance regress``)
    DIR/sweeps/<name>.yaml         scenario sweeps (``invariance sweep NAME``)

The shipped directory is the package data ``modules._configs`` (the repository's ``configs/``
folder, installed with the distribution), found with :mod:`importlib.resources`, so it works the
same in an editable checkout and in an installed wheel. User directories come on top of it:

* directories given with :func:`extra_config_dirs` (the command line's ``--configs DIR``), then
* the entries of ``INVARIANCE_CONFIGS`` (``os.pathsep``-separated, read at every call).

:func:`config_dirs` lists them highest priority first; a file of the same name in an earlier
directory wins (:func:`find_config`), and :func:`list_configs` merges all directories.
"""
from __future__ import annotations

import os
from contextlib import contextmanager
from importlib import resources
from pathlib import Path
from typing import Iterable, Iterator

from .errors import ConfigNotFoundError
from .suggestions import did_you_mean

#: environment variable naming user configuration directories (os.pathsep-separated)
ENV_VAR = "INVARIANCE_CONFIGS"
#: the package that holds the shipped configuration files
DATA_PACKAGE = "modules._configs"
#: subdirectories of a configuration directory
KINDS = ("modules", "robots", "experiments", "regression", "sweeps")

_extra_dirs: list[Path] = []


def shipped_configs() -> Path:
    """The configuration directory shipped in the distribution (``modules._configs``)."""
    try:
        root = resources.files(DATA_PACKAGE)
    except ModuleNotFoundError:
        raise ConfigNotFoundError(f"the shipped configuration package {DATA_PACKAGE!r} is not importable: "
                                  "install the project (pip install . or pip install -e .)") from None
    path = Path(str(root))
    if not path.is_dir():
        raise ConfigNotFoundError(f"{DATA_PACKAGE} ({root}) is not a directory on disk: install the "
                                  "project unpacked (pip installs wheels unpacked)")
    return path


def _as_dirs(entries: Iterable[str | os.PathLike], origin: str) -> list[Path]:
    dirs = []
    for entry in entries:
        for part in str(entry).split(os.pathsep):
            if not part:
                continue
            d = Path(part).expanduser()
            if not d.is_dir():
                raise ConfigNotFoundError(f"{origin}: {part}: no such directory")
            dirs.append(d.resolve())
    return dirs


def user_config_dirs() -> list[Path]:
    """The user's configuration directories, highest priority first (``--configs``, then the environment)."""
    env = os.environ.get(ENV_VAR, "")
    return [*_extra_dirs, *_as_dirs([env], ENV_VAR)]


def config_dirs() -> list[Path]:
    """Every configuration directory, highest priority first; the shipped one is last."""
    dirs: list[Path] = []
    for d in (*user_config_dirs(), shipped_configs()):
        if d not in dirs:
            dirs.append(d)
    return dirs


@contextmanager
def extra_config_dirs(dirs: Iterable[str | os.PathLike], origin: str = "--configs") -> Iterator[list[Path]]:
    """Add configuration directories (above ``INVARIANCE_CONFIGS``) while the block runs.

    Each entry may itself be an ``os.pathsep``-separated list. Yields the added directories.
    """
    added = _as_dirs(dirs, origin)
    before = list(_extra_dirs)
    _extra_dirs[:0] = added
    try:
        yield added
    finally:
        _extra_dirs[:] = before


def _check_kind(kind: str) -> None:
    if kind not in KINDS:
        raise ValueError(f"unknown configuration kind {kind!r} (one of {', '.join(KINDS)})")


def list_configs(kind: str, pattern: str = "*.yaml", dirs: Iterable[Path] | None = None) -> dict[str, Path]:
    """``{stem: path}`` of the ``kind`` files in every configuration directory (or in `dirs`,
    highest priority first), sorted by stem.

    A file in a higher-priority directory replaces a shipped file of the same name.
    """
    _check_kind(kind)
    found: dict[str, Path] = {}
    for d in (config_dirs() if dirs is None else dirs):
        for p in sorted((d / kind).glob(pattern)):
            found.setdefault(p.stem, p)
    return dict(sorted(found.items()))


def find_config(kind: str, name: str) -> Path:
    """The ``kind`` file called ``name`` (``.yaml`` added when `name` has no suffix) that wins.

    Raises :class:`ConfigNotFoundError` naming the directories searched and the available names.
    """
    _check_kind(kind)
    filename = name if Path(name).suffix else f"{name}.yaml"
    dirs = config_dirs()
    for d in dirs:
        p = d / kind / filename
        if p.is_file():
            return p
    names = list(list_configs(kind, f"*{Path(filename).suffix}"))
    hint = did_you_mean(Path(filename).stem, names)
    raise ConfigNotFoundError(f"no {kind} file {filename!r}{hint} in {', '.join(str(d / kind) for d in dirs)} "
                              f"(available: {', '.join(names) or 'none'})")
