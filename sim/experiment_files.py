"""Where experiment files are: a name in the configuration directories (the shipped
``configs/experiments/<name>.yaml`` and the user's, :mod:`modules.config_paths`) or a path.

:func:`experiment_path` is the one resolution the command line and :class:`sim.Experiment` use.
"""
from __future__ import annotations

import re
from pathlib import Path

from modules.config_paths import list_configs
from modules.suggestions import did_you_mean

from .experiment_config import ExperimentConfigError


def available_experiments() -> list[str]:
    """Names of the experiments in the configuration directories (shipped and the user's; sorted)."""
    return list(list_configs("experiments"))


def experiment_path(name_or_path: str | Path) -> Path:
    """The file of a shipped experiment name, or ``name_or_path`` itself if it is a path (a
    ``.yaml``/``.yml`` name, a path with a directory part, or an existing file).

    An unknown name raises :class:`ExperimentConfigError` listing the closest shipped names.
    """
    p = Path(name_or_path)
    if p.suffix in (".yaml", ".yml") or p.is_file() or len(p.parts) > 1:
        return p
    found = list_configs("experiments")
    if p.name in found:
        return found[p.name]
    names = list(found)
    raise ExperimentConfigError(f"unknown experiment {p.name!r}{did_you_mean(p.name, names)} "
                                f"(available: {', '.join(names)})")


def slug(label: str) -> str:
    """A label as a file or directory name: lower case, runs of other characters as ``_``."""
    return re.sub(r"[^a-z0-9]+", "_", label.lower()).strip("_") or "run"
