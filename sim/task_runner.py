"""Motion-generation and joint-control experiments (issue 7) through the same command line.

An experiment file with a top-level ``task`` key (``ik``, ``cartesian``, ``tracking``,
``admittance``) runs the matching function of :mod:`sim.joint_control.experiments` with ``params``
and writes DIR/metrics.json, DIR/timeseries.csv (the time series it returns), DIR/<task>.png and
DIR/config.resolved.yaml. ``--set params.key=value`` overrides a parameter.
"""
from __future__ import annotations

import csv
import json
from pathlib import Path

import numpy as np
import yaml

from modules.yaml_lines import LocatedYaml

from .experiment_config import ExperimentConfigError, apply_overrides

TASKS = ("ik", "cartesian", "tracking", "admittance")


def is_task_file(path: Path) -> bool:
    data = LocatedYaml.from_file(path).data
    return isinstance(data, dict) and "task" in data


def _write_series(series: dict, path: Path) -> Path | None:
    t = series.get("t")
    if t is None:
        return None
    cols = {"t": np.asarray(t)}
    for k, v in series.items():
        a = np.asarray(v)
        if k == "t" or a.shape[:1] != cols["t"].shape:
            continue
        if a.ndim == 1:
            cols[k] = a
        else:
            for i in range(a.reshape(len(a), -1).shape[1]):
                cols[f"{k}_{i}"] = a.reshape(len(a), -1)[:, i]
    with path.open("w", newline="") as f:
        w = csv.writer(f)
        w.writerow(cols)
        for row in zip(*cols.values()):
            w.writerow([repr(float(x)) for x in row])
    return path


def run_task(path: str | Path, out: str | Path, overrides: list[str] | None = None) -> dict:
    from .joint_control import experiments as ex

    path, out = Path(path), Path(out)
    doc = LocatedYaml.from_file(path)
    data = apply_overrides(doc.data, overrides or [])
    task = data.get("task")
    if task not in TASKS:
        raise ExperimentConfigError(f"{doc.where(('task',))}: task must be one of {TASKS} (value: {task!r})")
    unknown = set(data) - {"name", "description", "thesis", "task", "params"}
    if unknown:
        raise ExperimentConfigError(f"{doc.where((sorted(unknown)[0],))}: unknown key (known: name, description, "
                                    "thesis, task, params)")
    out.mkdir(parents=True, exist_ok=True)
    params = dict(data.get("params") or {})
    if task != "ik":
        params["figure"] = str(out / f"{task}.png")
    fn = {"ik": ex.ik_experiment, "cartesian": ex.cartesian_experiment, "tracking": ex.tracking_experiment,
          "admittance": ex.admittance_experiment}[task]
    try:
        result = fn(params)
    except KeyError as exc:
        raise ExperimentConfigError(f"{doc.where(('params',))}: {exc.args[0]}") from None
    (out / "metrics.json").write_text(json.dumps(result["metrics"], indent=2, default=float))
    _write_series(result.get("series", {}), out / "timeseries.csv")
    (out / "config.resolved.yaml").write_text(yaml.safe_dump({**data, "params": params}, sort_keys=False))
    return result
