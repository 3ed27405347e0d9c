"""What the command line prints after a run: numbers in a human format and aligned tables.

- :func:`human`: a number as a person reads it: fixed-point with a few decimals in the usual
  range, ``1.49e+11`` / ``3.2e-07`` outside it, ``-`` for a missing or non-finite value;
- :func:`format_table`: columns as wide as their widest cell (any length: a 60-character
  controller label keeps the columns aligned), text left-aligned, numbers right-aligned;
- :func:`safety_table`: the summary of a safety run, one row per controller; a column no
  controller has (e.g. ``max V_r`` for the invariance controllers) is left out, a cell a
  controller does not have is ``-``;
- :func:`metrics_listing`: the metrics of a task run, one ``key  value`` line each.
"""
from __future__ import annotations

import math
import numbers
from typing import Any, Mapping, Sequence

MISSING = "-"


def human(x: Any, decimals: int = 3) -> str:
    """``x`` with ``decimals`` decimals when 1e-3 <= |x| < 1e5 (or 0), else 3 significant digits
    in exponent form (``149172336451.75`` -> ``1.49e+11``); bools as ``yes``/``no``; None, NaN and
    inf as ``-``; other values as ``str``."""
    if x is None:
        return MISSING
    if isinstance(x, bool):
        return "yes" if x else "no"
    if isinstance(x, (int, float)) or hasattr(x, "__float__"):
        try:
            v = float(x)
        except (TypeError, ValueError):
            return str(x)
        if not math.isfinite(v):
            return MISSING
        if isinstance(x, numbers.Integral):
            return str(int(x)) if abs(int(x)) < 10**7 else f"{v:.3g}"
        if v == 0.0 or 1e-3 <= abs(v) < 1e5:
            return f"{v:.{decimals}f}"
        return f"{v:.3g}"
    if isinstance(x, (list, tuple)):
        return "[" + ", ".join(human(v, decimals) for v in x) + "]"
    return str(x)


def format_table(headers: Sequence[str], rows: Sequence[Sequence[str]], numeric: Sequence[bool] | None = None,
                 gap: int = 2) -> str:
    """``rows`` of cells (strings) under ``headers``, aligned: each column as wide as its widest
    cell; ``numeric[i]`` right-aligns column i (default: every column but the first)."""
    ncol = len(headers)
    if any(len(r) != ncol for r in rows):
        raise ValueError(f"every row needs {ncol} cells")
    numeric = [i > 0 for i in range(ncol)] if numeric is None else list(numeric)
    widths = [max(len(str(c)) for c in col) for col in zip(headers, *rows)]
    sep = " " * gap

    def line(cells) -> str:
        out = [str(c).rjust(w) if num else str(c).ljust(w) for c, w, num in zip(cells, widths, numeric)]
        return sep.join(out).rstrip()

    rule = sep.join("-" * w for w in widths)
    return "\n".join([line(headers), rule, *(line(r) for r in rows)])


def _us(m: Mapping, key: str) -> float | None:
    v = m.get(key)
    return None if v is None else 1e6 * float(v)


#: the columns of :func:`safety_table`: header, cell of a controller's metrics (None: not applicable)
SAFETY_COLUMNS: tuple[tuple[str, Any], ...] = (
    ("min dist [m]", lambda m: None if m.get("min_distance") is None else human(m["min_distance"], 4)),
    ("collision", lambda m: None if "collision" not in m else human(bool(m["collision"]))),
    ("first contact [s]", lambda m: None if m.get("first_contact_time") is None else human(m["first_contact_time"])),
    ("max V_r [1/m]", lambda m: None if m.get("max_V_r_max") is None else human(m["max_V_r_max"], 2)),
    ("t danger [s]", lambda m: None if m.get("time_in_danger") is None else human(m["time_in_danger"])),
    ("t emergency [s]", lambda m: None if m.get("time_in_emergency") is None else human(m["time_in_emergency"])),
    ("step mean / p99 [µs]", lambda m: None if m.get("control_time_mean") is None else
     f"{human(_us(m, 'control_time_mean'), 1)} / {human(_us(m, 'control_time_p99'), 1)}"),
)


def safety_table(metrics: Mapping[str, Mapping[str, Any]]) -> str:
    """The summary table of a safety run (module docstring): ``{label: metrics}`` -> text."""
    labels = list(metrics)
    cells = {h: [fn(metrics[label]) for label in labels] for h, fn in SAFETY_COLUMNS}
    kept = [h for h, _ in SAFETY_COLUMNS if any(c is not None for c in cells[h])]  # e.g. no contact: no time
    rows = [[label] + [cells[h][i] if cells[h][i] is not None else MISSING for h in kept]
            for i, label in enumerate(labels)]
    return format_table(["controller", *kept], rows)


def metrics_listing(metrics: Mapping[str, Any], indent: str = "  ") -> str:
    """One ``key  value`` line per metric, keys padded to the longest, values through :func:`human`."""
    if not metrics:
        return ""
    width = max(len(str(k)) for k in metrics)
    return "\n".join(f"{indent}{str(k):<{width}}  {human(v, 4)}" for k, v in metrics.items())
