""""Did you mean ...?" for a misspelled name: the one helper every name lookup uses (robots,
modules, experiments, configuration files), :func:`did_you_mean`, built on :mod:`difflib`."""
from __future__ import annotations

import difflib
from typing import Iterable


def close_names(name: str, candidates: Iterable[str], n: int = 3, cutoff: float = 0.6) -> list[str]:
    """Up to ``n`` of ``candidates`` closest to ``name``, best first: a case-insensitive equal
    name first, then :func:`difflib.get_close_matches` on lower-case names (ratio >= ``cutoff``)."""
    names = list(dict.fromkeys(str(c) for c in candidates))
    lower: dict[str, str] = {}
    for c in names:
        lower.setdefault(c.lower(), c)
    key = str(name).strip().lower()
    out = [lower[key]] if key in lower and lower[key] != name else []
    for match in difflib.get_close_matches(key, list(lower), n=n + 1, cutoff=cutoff):
        c = lower[match]
        if c not in out and c != name:
            out.append(c)
    return out[:n]


def did_you_mean(name: str, candidates: Iterable[str], n: int = 3, cutoff: float = 0.6) -> str:
    """``"; did you mean a, b?"`` with the :func:`close_names` of ``name``, or ``""`` if none is close."""
    close = close_names(name, candidates, n, cutoff)
    return f"; did you mean {', '.join(close)}?" if close else ""
