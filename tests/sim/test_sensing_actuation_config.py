"""The ``sensing:`` and ``actuation:`` entries of a safety experiment: their defaults, and errors
that name the file, the line and the key (or the --set override)."""
from __future__ import annotations

import re

import pytest

from sim.experiment_config import ExperimentConfigError, load_experiment

BASE = """\
name: axes
robot: indy7
duration: 0.5
dt: 0.001
mode: {mode}
control_points:
  - {{name: tool, frame: tool}}
controllers:
  - {{label: a}}
sensing:
  rate: {rate}
  latency: {latency}
  noise: 0.002
  seed: 3
{actuation}"""


def _write(tmp_path, mode="dynamic", rate=100.0, latency=0.02, actuation="actuation:\n  pid_rate: 4000.0\n"):
    path = tmp_path / "axes.yaml"
    path.write_text(BASE.format(mode=mode, rate=rate, latency=latency, actuation=actuation))
    return path


def test_both_entries_load_with_their_defaults(tmp_path):
    spec, _ = load_experiment(_write(tmp_path))
    assert spec.mode == "dynamic"
    assert (spec.sensing.rate, spec.sensing.latency, spec.sensing.noise, spec.sensing.seed) == (100.0, 0.02, 0.002, 3)
    assert (spec.actuation.pid_rate, spec.actuation.bandwidth, spec.actuation.feedforward) == (4000.0, None, "gravity")
    spec, _ = load_experiment(_write(tmp_path, mode="kinematic", actuation=""), ["sensing=null"])
    assert spec.sensing is None and spec.actuation is None  # ideal sensing, commanded motion followed exactly
    spec, _ = load_experiment(_write(tmp_path, actuation=""))
    assert spec.actuation is None  # mode: dynamic with the actuation defaults


@pytest.mark.parametrize("edit, line, key, message", [
    (dict(latency=-0.01), 12, "sensing.latency", "greater than or equal to 0"),
    (dict(rate=2000.0), 11, "sensing.rate", "must not exceed the control rate 1/dt = 1000 Hz"),
    (dict(rate=10.0), 11, "sensing.rate", "greater than or equal to 30"),
    (dict(actuation="actuation:\n  pid_rate: 4500.0\n"), 16, "actuation.pid_rate",
     "whole multiple of the control rate 1/dt = 1000 Hz"),
    (dict(actuation="actuation:\n  pid_rate: 4000.0\n  bandwith: 20\n"), 17, "actuation.bandwith",
     "Extra inputs are not permitted"),
    (dict(mode="kinematic"), 15, "actuation", "only meaningful with mode: dynamic"),
])
def test_errors_name_the_file_line_and_key(tmp_path, edit, line, key, message):
    path = _write(tmp_path, **edit)
    with pytest.raises(ExperimentConfigError) as err:
        load_experiment(path)
    assert str(err.value).startswith(f"{path}:{line}: field '{key}': ")
    assert message in str(err.value)


def test_unknown_sensing_key_is_named(tmp_path):
    path = tmp_path / "axes.yaml"
    path.write_text(_write(tmp_path).read_text().replace("  seed: 3\n", "  seed: 3\n  jitter: 0.001\n"))
    with pytest.raises(ExperimentConfigError, match=re.escape(f"{path}:15: field 'sensing.jitter': Extra inputs")):
        load_experiment(path)


def test_override_errors_name_the_override(tmp_path):
    path = _write(tmp_path)
    with pytest.raises(ExperimentConfigError, match=r"^--set sensing\.seed=1\.5: field 'sensing\.seed'"):
        load_experiment(path, ["sensing.seed=1.5"])
    with pytest.raises(ExperimentConfigError, match=r"^--set actuation\.pid_rate=4100: field 'actuation\.pid_rate': "
                                                    r"pid_rate must be a whole multiple of the control rate "
                                                    r"1/dt = 500 Hz"):
        load_experiment(path, ["dt=0.002", "actuation.pid_rate=4100"])
    with pytest.raises(ExperimentConfigError, match=r"^--set sensing\.noise=0\.5: field 'sensing\.noise'.*0\.1"):
        load_experiment(path, ["sensing.noise=0.5"])


def test_the_acceleration_limit_is_checked(tmp_path):
    """``acceleration_limit`` [rad/s²]: None by default, a positive number, named with its line when
    wrong (the world ramps velocity commands at it: tests/sim/test_world.py)."""
    spec, _ = load_experiment(_write(tmp_path))
    assert spec.acceleration_limit is None
    spec, _ = load_experiment(_write(tmp_path), ["acceleration_limit=40.0"])
    assert spec.acceleration_limit == 40.0
    path = tmp_path / "bad.yaml"
    path.write_text(_write(tmp_path).read_text().replace("mode: dynamic\n", "mode: dynamic\nacceleration_limit: -3\n"))
    with pytest.raises(ExperimentConfigError) as err:
        load_experiment(path)
    assert str(err.value).startswith(f"{path}:6: field 'acceleration_limit': ")
    assert "greater than 0" in str(err.value)
