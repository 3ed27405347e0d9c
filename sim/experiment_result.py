"""The one result type of every experiment kind (see :mod:`sim.experiment`)."""
from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import yaml

from .experiment_config import AnyExperiment
from .experiment_files import slug
from .recorder import plain, write_json


@dataclass
class ExperimentResult:
    """What a run gives, for every kind: metrics and recorders by label, the resolved config."""

    spec: AnyExperiment
    out: Path | None  # the output directory, None for a run in memory
    metrics: dict  # label -> metrics
    recorders: dict  # label -> sim.recorder.Recorder (the time series)
    resolved: dict  # the experiment as run
    files: list[Path] = field(default_factory=list)  # the files written

    @property
    def kind(self) -> str:
        """The experiment's kind."""
        return self.spec.kind

    @property
    def series(self) -> dict:
        """label -> {column: array} (see :meth:`sim.recorder.Recorder.arrays`)."""
        return {label: rec.arrays() for label, rec in self.recorders.items()}

    def save(self, out: str | Path, parquet: bool = False) -> list[Path]:
        """Write config.resolved.yaml, metrics.json and every label's time series (CSV; with
        ``parquet`` also Parquet, see :mod:`sim.recorder`) and metrics into ``out``."""
        out = Path(out)
        out.mkdir(parents=True, exist_ok=True)
        written: list[Path] = []
        for label, rec in self.recorders.items():
            written += rec.write(out / slug(label), metrics=self.metrics[label], parquet=parquet).values()
        path = out / "config.resolved.yaml"
        path.write_text(yaml.safe_dump(plain(self.resolved), sort_keys=False))
        written += [path, write_json(out / "metrics.json", self.metrics)]
        self.out = out
        self.files += written
        return written
