"""Running a sweep: its scenarios on Dask (or in this process), rows streamed to the table, resume.

:func:`run_sweep` runs the scenarios of a :class:`~sim.sweep_config.Sweep` that ``DIR`` does not
hold yet and returns every row:

- executor: ``scheduler="tcp://HOST:8786"`` uses an existing Dask cluster (``dask scheduler`` +
  ``dask worker``, dask-jobqueue, ...; an unreachable one is a :class:`SweepError` after
  ``timeout`` seconds); else an embedded ``dask.distributed.LocalCluster`` of ``workers`` worker
  processes (default: the machine's cores) with one thread each; ``workers=0`` runs in this process.
- a task is one scenario, :func:`scenario_rows`: the scenario is drawn (:mod:`sim.sweep_scenarios`)
  and each controller runs in its own world (:func:`sim.runner.simulate`, one controller at a
  time, so a controller that raises gives its own error row); a scenario that cannot be drawn gives
  an error row per controller. Nothing raises out of a task; a worker that dies gives error rows too.
- per worker process, what repeats across scenarios is kept: the assembled robots and their
  Pinocchio models, the λ1 suprema (keyed by robot, points, weight, samples), the compiled kernels
  (on disk in ``$INVARIANCE_CACHE``, shared by the workers under file locks: :mod:`invariance.cache`).
- ``DIR/results.csv`` gets each scenario's rows as it finishes (:mod:`sim.sweep_table`);
  ``DIR/sweep.json`` holds the sweep's name, source, SHA-256 and size: ``resume=True`` runs only
  the scenarios missing from the table and refuses a DIR made by another sweep file (or by this
  one since changed); without it, a DIR that holds a table is refused.
- a tqdm bar (stderr): scenarios done/total, ETA, the running collision count per controller.

Rows do not depend on the executor or the number of workers (except ``wall_time``).
"""
from __future__ import annotations

import json
import logging
import os
import time
import warnings
from functools import lru_cache
from pathlib import Path
from typing import Any, Callable, Iterable, cast

from .errors import ExperimentError
from .sweep_config import Sweep, sweep_from_data
from .sweep_table import RESULTS, append_rows, complete, read_complete, write_parquet

log = logging.getLogger(__name__)

SWEEP_FILE = "sweep.json"
_LAMBDA_SUPREMA: dict = {}  # per process: λ1 suprema by (robot, points, weight, samples)


class SweepError(ExperimentError, ValueError):
    """A sweep cannot run as asked (an unreachable scheduler, a DIR of another sweep, ...)."""


# ----------------------------------------------------------------------------- one scenario (a task)
@lru_cache(maxsize=8)
def _sweep_of(text: str) -> Sweep:
    return sweep_from_data(json.loads(text))


def _error(exc: BaseException) -> str:
    message = " ".join(str(exc).split()) or type(exc).__name__
    return f"{type(exc).__name__}: {message}"[:500]


def _outcome(result, label: str) -> dict:
    m = result.metrics[label]
    arrays = result.recorders[label].arrays()
    initial = [float(arrays[c][0]) for c in arrays if c.startswith("d_") and len(arrays[c])]
    md = m.get("min_distance")
    return {"collision": bool(m["collision"]), "min_distance": None if md is None else float(md),
            "initial_distance": min(initial) if initial else None,
            "first_contact_time": m.get("first_contact_time")}


def scenario_rows(sweep_json: str, k: int, config_dirs: Iterable[str] = ()) -> list[dict]:
    """The rows of scenario ``k`` (one per compared controller) of the sweep given as JSON text;
    never raises: a failure is an error row (module docstring). What a Dask worker runs."""
    from modules.config_paths import extra_config_dirs

    from .experiment_config import ExperimentSpec, validate_experiment
    from .runner import simulate
    from .sweep_geometry import robot_model
    from .sweep_scenarios import scenario

    sweep = _sweep_of(sweep_json)
    labels = sweep.spec.labels()
    try:
        with extra_config_dirs([d for d in config_dirs if os.path.isdir(d)]):
            scen = scenario(sweep, k)
            robot, model = robot_model(scen.data["robot"])
            rows = []
            for entry, label in zip(sweep.spec.controller_entries(), labels):
                row: dict[str, Any] = {"scenario": k, "controller": label, **scen.labels}
                t0 = time.perf_counter()
                try:
                    data = dict(scen.data, controllers=[entry])
                    spec = cast(ExperimentSpec, validate_experiment(data, check_robot=False))
                    result = simulate(spec, data, robot=robot, model=model, lam_cache=_LAMBDA_SUPREMA)
                    row.update(_outcome(result, label))
                except Exception as exc:  # noqa: BLE001 - an error row, the sweep goes on
                    row["error"] = _error(exc)
                row["wall_time"] = time.perf_counter() - t0
                rows.append(complete(row))
            return rows
    except Exception as exc:  # noqa: BLE001 - the scenario itself could not be drawn
        return error_rows(k, labels, exc)


def error_rows(k: int, labels: list[str], exc: BaseException) -> list[dict]:
    """One error row per controller for a scenario that failed as a whole."""
    return [complete({"scenario": k, "controller": label, "error": _error(exc)}) for label in labels]


# ----------------------------------------------------------------------------- the output folder
def _sweep_info(sweep: Sweep) -> dict:
    return {"name": sweep.name, "source": str(sweep.path) if sweep.path else None, "sha256": sweep.sha256,
            "scenarios": sweep.spec.scenarios, "controllers": sweep.spec.labels()}


def prepare_output(sweep: Sweep, out: Path, resume: bool) -> list[dict]:
    """Check ``out`` for this sweep and write ``sweep.json``; the rows already done (resume)."""
    table, info_path = out / RESULTS, out / SWEEP_FILE
    if out.exists() and not out.is_dir():
        raise SweepError(f"--out {out}: is a file")
    if resume:
        if not info_path.is_file():
            raise SweepError(f"--resume: {out} holds no sweep ({SWEEP_FILE} missing)")
        info = json.loads(info_path.read_text())
        if info.get("sha256") != sweep.sha256:
            raise SweepError(f"--resume: {out} was started from another sweep file (or this one has changed since: "
                             f"sha256 {str(info.get('sha256'))[:12]} there, {sweep.sha256[:12]} now); "
                             "resume with that file or choose another --out")
        return read_complete(table, sweep.spec.labels())
    if table.exists() and table.stat().st_size:
        raise SweepError(f"--out {out} already holds a sweep ({RESULTS}): --resume continues it, or choose "
                         "another --out")
    out.mkdir(parents=True, exist_ok=True)
    tmp = out / f".{SWEEP_FILE}.tmp-{os.getpid()}"
    tmp.write_text(json.dumps(_sweep_info(sweep), indent=2) + "\n")
    os.replace(tmp, info_path)
    return []


# ----------------------------------------------------------------------------- executors
def _client(scheduler: str | None, workers: int | None, timeout: float):
    """A Dask client of the cluster at ``scheduler`` or of a new LocalCluster (and that cluster)."""
    try:
        from dask.distributed import Client, LocalCluster
    except ImportError as exc:  # a dependency; a broken install only
        raise SweepError(f"dask.distributed is not importable ({exc}): pip install 'dask[distributed]'") from None
    if scheduler is not None:
        try:
            return Client(scheduler, timeout=timeout), None
        except (OSError, TimeoutError, ValueError) as exc:
            raise SweepError(f"cannot reach the Dask scheduler at {scheduler} within {timeout:g} s "
                             f"({type(exc).__name__}: {' '.join(str(exc).split())[:200]})") from None
    n = workers or os.cpu_count() or 1
    with warnings.catch_warnings():  # the scheduler's HTTP port (8787) taken by another cluster: it picks another
        warnings.filterwarnings("ignore", message="Port .* is already in use", category=UserWarning)
        cluster = LocalCluster(n_workers=n, threads_per_worker=1, processes=True, dashboard_address=None,
                               silence_logs=logging.ERROR)
    return Client(cluster), cluster


def _run_dask(sweep_json: str, todo: list[int], dirs: list[str], labels: list[str], scheduler: str | None,
              workers: int | None, timeout: float, on_rows: Callable[[list[dict]], None]) -> None:
    from dask.distributed import as_completed

    client, cluster = _client(scheduler, workers, timeout)
    try:
        payload = client.scatter(sweep_json, broadcast=True)
        futures = {client.submit(scenario_rows, payload, k, dirs, pure=False, priority=-k): k for k in todo}
        for fut in as_completed(futures):
            k = futures[fut]
            try:
                rows = fut.result()
            except Exception as exc:  # noqa: BLE001 - e.g. KilledWorker: the scenario's error rows
                rows = error_rows(k, labels, exc)
            fut.release()
            on_rows(rows)
    finally:
        client.close()
        if cluster is not None:
            cluster.close()


# ----------------------------------------------------------------------------- the sweep
class _SweepCounter:
    """The sweep's :class:`sim.progress.Counter`: scenarios done/total, ETA and the running
    collision count per controller (in a log: a line every 5 % and at the end)."""

    def __init__(self, total: int, done_rows: list[dict], labels: list[str], enabled: bool, name: str):
        from .progress import Counter

        self.labels = labels
        self.collisions = dict.fromkeys(labels, 0)
        for r in done_rows:
            if r.get("collision"):
                self.collisions[r["controller"]] = self.collisions.get(r["controller"], 0) + 1
        self.counter = Counter(f"sweep {name}", total, unit="scenario", initial=len({r["scenario"] for r in done_rows}),
                               log_every=max(1, total // 20), quiet=not enabled)
        self.counter.set_status(self._text())

    def _text(self) -> str:
        return "collisions: " + ", ".join(f"{label} {self.collisions.get(label, 0)}" for label in self.labels)

    def update(self, rows: list[dict]) -> None:
        for r in rows:
            if r.get("collision"):
                self.collisions[r["controller"]] = self.collisions.get(r["controller"], 0) + 1
        self.counter.advance(1, self._text())

    def close(self) -> None:
        self.counter.close()


def run_sweep(sweep: Sweep, out: str | Path, *, workers: int | None = None, scheduler: str | None = None,
              resume: bool = False, only: list[int] | None = None, progress: bool = True,
              timeout: float = 10.0, config_dirs: Iterable[str] | None = None) -> list[dict]:
    """Run the missing scenarios of ``sweep`` into ``out`` (module docstring); every row, sorted by
    scenario and controller order. ``only``: just these scenario ids."""
    from modules.config_paths import user_config_dirs

    from .run_output import output_lock

    out = Path(out)
    n = sweep.spec.scenarios
    wanted = sorted(set(only)) if only is not None else list(range(n))
    bad = [k for k in wanted if not 0 <= k < n]
    if bad:
        raise SweepError(f"--only {bad[0]}: the sweep {sweep.name!r} has scenarios 0..{n - 1}")
    labels = sweep.spec.labels()
    dirs = [str(d) for d in (config_dirs if config_dirs is not None else user_config_dirs())]
    with output_lock(out):
        done_rows = prepare_output(sweep, out, resume)
        done = {r["scenario"] for r in done_rows}
        todo = [k for k in wanted if k not in done]
        table = out / RESULTS
        new_rows: list[dict] = []
        bar = _SweepCounter(len(wanted), [r for r in done_rows if r["scenario"] in set(wanted)], labels, progress,
                        sweep.name)

        def on_rows(rows: list[dict]) -> None:
            append_rows(table, rows)
            new_rows.extend(rows)
            bar.update(rows)

        sweep_json = json.dumps(sweep.data, sort_keys=True, default=str)
        try:
            if todo and workers == 0 and scheduler is None:
                for k in todo:
                    on_rows(scenario_rows(sweep_json, k, dirs))
            elif todo:
                _run_dask(sweep_json, todo, dirs, labels, scheduler, workers, timeout, on_rows)
        except KeyboardInterrupt as exc:
            exc.partial = out  # type: ignore[attr-defined]  # the CLI names where the rows are
            raise
        finally:
            bar.close()
        order = {label: i for i, label in enumerate(labels)}
        rows = sorted(done_rows + new_rows, key=lambda r: (r["scenario"], order.get(r["controller"], len(order))))
        write_parquet(rows, out / "results.parquet")
    return rows


def export_scenario(sweep: Sweep, k: int, path: str | Path) -> Path:
    """Write scenario ``k`` as an experiment file at ``path`` (``invariance run PATH`` runs it as the sweep does)."""
    import yaml

    from .sweep_scenarios import scenario

    scen = scenario(sweep, k)
    path = Path(path)
    header = (f"# scenario {k} of sweep {sweep.name} (sha256 {sweep.sha256[:12]}), written by "
              f"invariance sweep --export; labels: {json.dumps(scen.labels)}\n")
    path.write_text(header + yaml.safe_dump(scen.data, sort_keys=False, width=120))
    return path
