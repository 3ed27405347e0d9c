"""The family of the simulation layer's exceptions, under the project's root
:class:`modules.errors.InvarianceError`.

    InvarianceError                           modules.errors
    └── ExperimentError                       sim/ (this module)
        ├── ExperimentConfigError (ValueError)    sim.experiment_config: an invalid experiment file
        ├── SimError (ValueError)                 sim.world: an invalid simulation set-up or command
        ├── OutputDirError (ValueError)           sim.run_output: an --out that is a file, foreign, or not movable
        │   └── OutputLockedError                     another run is writing the same folder
        ├── ParquetUnavailableError (ImportError) sim.recorder: Parquet asked for without the parquet extra
        ├── RunDirError (ValueError)              sim.recorded_run: a run directory that cannot be read back
        └── ReplayError (ValueError)              sim.replay: a bad replay option, a run without a replay

The concrete classes stay beside the code that raises them.
"""
from __future__ import annotations

from modules.errors import InvarianceError


class ExperimentError(InvarianceError):
    """Base class of the errors of the simulation and experiment layer (sim/)."""
