"""The Python API of the experiments: load a file (a shipped name or a path), run it, read the result.

    from sim import Experiment

    exp = Experiment.load("indy7_singular_approach", ["duration=1.0"])   # or {"duration": 1.0}
    result = exp.run()                      # in memory: nothing is written
    result.metrics["repulsive + PSD"]["min_distance"]
    result.recorders["repulsive + PSD"].arrays()["mu_cp5"]
    exp.run(out="runs/x", plots=True)       # also writes the files below

Every kind (``safety``, ``ik``, ``cartesian``, ``tracking``, ``admittance``; see
:mod:`sim.experiment_config`) gives an :class:`ExperimentResult` with one entry per run label (a
safety experiment: its controllers; a task: one run, labelled by its kind). ``run(out=DIR)`` writes

    DIR/config.resolved.yaml        the experiment as run (overrides and defaults resolved)
    DIR/metrics.json                {label: metrics}
    DIR/<slug>/timeseries.csv       the label's time series, 9 significant digits (sim.recorder)
    DIR/<slug>/timeseries.parquet   with parquet=True (the ``parquet`` extra: pyarrow), float64
    DIR/<slug>/metrics.json         the label's metrics
    DIR/*.png                       with plots=True (sim.plots)
    DIR/<slug>/run.mp4|gif          with video="mp4"|"gif" (safety: sim.video, replayed after the run)
    DIR/replay.html                 with replay=True (safety: sim.replay, the run in the browser)
    DIR/<robot>.urdf                safety experiments: the URDF export PyBullet loaded
    DIR/run.json                    {"status": "complete", start and end time, argv, version, ...}

and lists them in ``result.files``. The folder is written atomically (see :mod:`sim.run_output`):
a run that is interrupted or fails leaves an earlier DIR as it was and its own output in
``DIR.incomplete``; a second run into DIR while one runs is refused. ``invariance run`` is this API.
"""
from __future__ import annotations

from pathlib import Path
from typing import Callable, cast

from .experiment_config import (
    AnyExperiment,
    ExperimentSpec,
    TaskExperiment,
    apply_overrides,
    load_experiment,
    validate_experiment,
)
from .experiment_files import experiment_path
from .experiment_result import ExperimentResult

Progress = Callable[[str, int, int, float], None]  # (label, step, total steps, simulated time)


class Experiment:
    """A validated experiment file; :meth:`run` simulates it (see the module docstring)."""

    def __init__(self, spec: AnyExperiment, config: dict | None = None, path: Path | None = None):
        self.spec = spec
        self.config = spec.model_dump(mode="json") if config is None else config  # plain data, after overrides
        self.path = path

    @classmethod
    def load(cls, name_or_path: str | Path, overrides: list[str] | dict | None = None) -> "Experiment":
        """A shipped name (``indy7_singular_approach``) or a file; ``overrides`` as ``--set``
        (``["duration=1", "controllers.1.k_p=2"]``) or ``{"duration": 1.0}``."""
        path = experiment_path(name_or_path)
        spec, config = load_experiment(path, overrides)
        return cls(spec, config, path)

    @classmethod
    def from_spec(cls, spec: AnyExperiment, overrides: list[str] | dict | None = None) -> "Experiment":
        """An experiment from a model built in Python (``overrides`` applied and validated again)."""
        if not overrides:
            return cls(spec)
        config = apply_overrides(spec.model_dump(mode="json"), overrides)
        return cls(validate_experiment(config), config)

    @property
    def name(self) -> str:
        """The experiment's name."""
        return self.spec.name

    @property
    def kind(self) -> str:
        """The experiment's kind (``safety``, ``ik``, ``cartesian``, ``tracking``, ``admittance``)."""
        return self.spec.kind

    def __repr__(self) -> str:
        return f"Experiment({self.name!r}, kind={self.kind!r}{f', path={str(self.path)!r}' if self.path else ''})"

    def run(self, out: str | Path | None = None, plots: bool = False,
            progress: Progress | None = None, video: str | None = None, fps: float = 30.0,
            resolution: str | tuple[int, int] = (640, 480), parquet: bool = False,
            replay: bool = False) -> ExperimentResult:
        """Simulate; write the files into ``out`` only if given (``plots``, ``video`` and ``replay`` need ``out``).

        ``video="mp4"|"gif"`` also renders each controller's recorded run to ``<slug>/run.<video>``
        at ``fps`` frames per second and ``resolution`` (``"WxH"`` or a pair), see :mod:`sim.video`
        (safety experiments only; the options are checked before the simulation). ``replay=True``
        also writes ``replay.html``, the run in the browser at ``fps`` frames per second
        (:mod:`sim.replay`; safety experiments only).

        With ``out`` the run is atomic (:mod:`sim.run_output`): the files go into a partial folder
        beside ``out`` that replaces ``out`` only once complete; a second run into ``out`` meanwhile
        is refused (:class:`~sim.run_output.OutputLockedError`); an interrupted or failed run leaves
        ``out`` as it was and its own output in ``<out>.incomplete`` (``run.json`` says why).

        ``parquet=True`` also writes each time series as Parquet (checked before the simulation:
        :class:`~sim.recorder.ParquetUnavailableError` without the ``parquet`` extra)."""
        if plots and out is None:
            raise ValueError("plots are written as PNG files: give out (a directory)")
        if parquet:
            from .recorder import require_parquet

            if out is None:
                raise ValueError("Parquet is a file format: give out (a directory)")
            require_parquet()
        if video is not None:
            from .video import VideoError, check_options

            check_options(video, fps, resolution)
            if out is None:
                raise VideoError("a video is written as a file: give out (a directory)")
            if self.kind != "safety":
                raise VideoError(f"videos are made of safety experiments, not of kind {self.kind!r}")
        if replay:
            from .replay import ReplayError

            if out is None:
                raise ReplayError("a replay is written as a file: give out (a directory)")
            if self.kind != "safety":
                raise ReplayError(f"replays are made of safety experiments, not of kind {self.kind!r}")
            if not (isinstance(fps, (int, float)) and fps > 0 and fps < float("inf")):
                raise ReplayError(f"fps={fps!r}: must be a positive number")
        if out is None:
            return self._simulate(None, progress)
        from .run_output import RUN_FILE, atomic_output

        out = Path(out)
        info = {"experiment": self.name, "kind": self.kind, "source": str(self.path) if self.path else None}
        with atomic_output(out, info) as partial:
            result = self._simulate(partial, progress)
            result.save(partial, parquet=parquet)
            if plots:
                from .plots import plot_experiment

                result.files += plot_experiment(result)
            if video is not None:
                from .video import render_videos

                result.files += render_videos(result, partial, video, fps, resolution)
            if replay:
                from .recorded_run import RecordedRun
                from .replay import FILE_NAME, write_replay

                result.files.append(write_replay(RecordedRun.from_result(result), partial / FILE_NAME, fps))
        result.out = out
        result.files = [out / p.relative_to(partial) for p in result.files] + [out / RUN_FILE]
        return result

    def _simulate(self, out: Path | None, progress: Progress | None) -> ExperimentResult:
        if self.kind == "safety":
            from .runner import simulate

            return simulate(cast(ExperimentSpec, self.spec), self.config, out, progress)
        from .task_runner import run_task

        return run_task(cast(TaskExperiment, self.spec), self.config, progress)


def run_experiment(path_or_spec, out: str | Path | None = None, overrides: list[str] | dict | None = None,
                   progress: Callable[[str, int, int, float], None] | None = None,
                   plots: bool = True) -> ExperimentResult:
    """:meth:`sim.experiment.Experiment.run` of a file, shipped name or model (any kind); files
    only if ``out`` is given (plots need it)."""
    if isinstance(path_or_spec, (str, Path)):
        exp = Experiment.load(path_or_spec, overrides)
    else:
        exp = Experiment.from_spec(path_or_spec, overrides)
    return exp.run(out, plots=plots and out is not None, progress=progress)
