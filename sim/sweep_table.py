"""The results table of a sweep: ``DIR/results.csv``, one row per scenario × controller.

Columns (:data:`COLUMNS`): the scenario id and its slice labels (robot, approach kind, speed and
speed band, near-singular start and σ_min of the focus point's J_v, object count and radius,
duration), the sensing and actuation values, the controller label, and the outcome: collision,
min_distance and initial_distance [m] (the true distance at t = 0, the same for every controller),
first_contact_time [s], wall_time [s] of the simulation, error (``Type: message`` of a scenario or
controller that raised; its outcome columns are empty).

The rows of a scenario are appended in one write and flushed (and fsync-ed) as soon as it
finishes, so a killed sweep loses at most the scenario being written. :func:`read_complete` reads
the file back, drops a partial last line and the rows of a scenario that lacks a controller, and
rewrites the file without them (atomically), which is what ``--resume`` starts from. Numbers are
written with ``repr`` (exact float64 round trip); booleans as ``true``/``false``; missing values empty.
:func:`write_parquet` writes ``results.parquet`` beside it when ``pyarrow`` is importable.
"""
from __future__ import annotations

import csv
import io
import math
import os
from pathlib import Path
from typing import Any, Iterable

from .errors import ExperimentError

COLUMNS = ("scenario", "controller", "robot", "approach", "speed", "speed_band", "near_singular", "sigma_min",
           "focus_point", "n_objects", "radius", "duration", "sensing", "sensing_rate", "sensing_latency",
           "sensing_noise", "mode", "collision", "min_distance", "initial_distance", "first_contact_time",
           "wall_time", "error")
INTS = {"scenario", "n_objects"}
BOOLS = {"near_singular", "collision"}
FLOATS = {"speed", "sigma_min", "radius", "duration", "sensing_rate", "sensing_latency", "sensing_noise",
          "min_distance", "initial_distance", "first_contact_time", "wall_time"}
RESULTS = "results.csv"


class TableError(ExperimentError, ValueError):
    """The results file is not a sweep table of this version (another header)."""


def complete(row: dict) -> dict:
    """``row`` with every column (missing ones None), in the table's order."""
    return {c: row.get(c) for c in COLUMNS}


def _cell(value: Any) -> str:
    if value is None:
        return ""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        return repr(value) if math.isfinite(value) else ("inf" if value > 0 else ("-inf" if value < 0 else "nan"))
    return str(value)


def _parse(column: str, text: str) -> Any:
    if text == "":
        return None
    if column in INTS:
        return int(text)
    if column in BOOLS:
        return text == "true"
    if column in FLOATS:
        return float(text)
    return text


def format_rows(rows: Iterable[dict]) -> str:
    """CSV lines of ``rows`` (no header)."""
    buf = io.StringIO()
    writer = csv.writer(buf, lineterminator="\n")
    for row in rows:
        writer.writerow([_cell(row.get(c)) for c in COLUMNS])
    return buf.getvalue()


def header() -> str:
    """The header line."""
    return ",".join(COLUMNS) + "\n"


def append_rows(path: Path, rows: list[dict]) -> None:
    """Append ``rows`` to the table at ``path`` (its header first if the file is new), flushed and synced."""
    new = not path.exists() or path.stat().st_size == 0
    with open(path, "a", encoding="utf-8", newline="") as fh:
        fh.write((header() if new else "") + format_rows(rows))
        fh.flush()
        os.fsync(fh.fileno())


def parse_rows(text: str) -> list[dict]:
    """Typed rows of a table's text (header first); :class:`TableError` for another header."""
    lines = text.splitlines(keepends=True)
    if not lines:
        return []
    if lines[0] != header():
        raise TableError(f"not a results table of this version (header {lines[0].strip()[:80]!r})")
    rows = []
    for record in csv.reader(io.StringIO("".join(lines[1:]))):
        if len(record) != len(COLUMNS):
            continue
        rows.append({c: _parse(c, v) for c, v in zip(COLUMNS, record)})
    return rows


def read_rows(path: Path) -> list[dict]:
    """Every complete row of the table at ``path`` (none if it does not exist)."""
    if not path.exists():
        return []
    text = path.read_text(encoding="utf-8")
    return parse_rows(text[: text.rfind("\n") + 1])


def read_complete(path: Path, labels: list[str]) -> list[dict]:
    """The rows of the scenarios that have a row for every controller in ``labels``; the file is
    rewritten (atomically) with only those when it held anything else (module docstring)."""
    if not path.exists():
        return []
    text = path.read_text(encoding="utf-8")
    rows = parse_rows(text[: text.rfind("\n") + 1])
    by_scenario: dict[int, dict[str, dict]] = {}
    for row in rows:
        by_scenario.setdefault(row["scenario"], {})[row["controller"]] = row
    done = {k for k, got in by_scenario.items() if set(labels) <= set(got)}
    keep = [row for row in rows if row["scenario"] in done and row["controller"] in labels]
    cleaned = header() + format_rows(keep)
    if cleaned != text:
        tmp = path.with_name(f".{path.name}.tmp-{os.getpid()}")
        tmp.write_text(cleaned, encoding="utf-8")
        os.replace(tmp, path)
    return keep


def write_parquet(rows: list[dict], path: Path) -> Path | None:
    """``rows`` as Parquet at ``path`` if ``pyarrow`` is importable (else None)."""
    try:
        import pyarrow as pa
        import pyarrow.parquet as pq
    except ImportError:
        return None
    table = pa.Table.from_pylist([{c: row.get(c) for c in COLUMNS} for row in rows])
    tmp = path.with_name(f".{path.name}.tmp-{os.getpid()}")
    pq.write_table(table, tmp)
    os.replace(tmp, path)
    return path
