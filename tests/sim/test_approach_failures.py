"""Scenarios of the ``approach`` sweep that invariance control with the preparatory constraint lost
(issue 13's failure classes): a fast ball along the singular direction of the elbow point cp3.

Scenario 132 (modman6, 0.86 m/s toward cp3 along its singular direction, sensed at 710 Hz with
23 ms latency and σ = 3.6 mm, dynamic actuation): the repulsive row of cp3 has no authority
(‖A_r‖ ≈ 0.01-0.07) and h_p starts at 2.1 above its threshold. With the thesis's rule (a
preparatory row considered only once its repulsive row is in I, ``prep_horizon: 0``) the recovery
starts 0.22 s before contact and the ball hits the elbow (min distance -7.6 mm); with the
preparatory takeover (``prep_horizon: auto``, 0.28 s at 40 rad/s²) it starts at first sight and the
arm keeps 48 mm. Both with x to the ball's centre (``object_size: false``, the default); with x from
its surface (``object_size: true``: the ball's radius and the tracker's margin in the rows) the danger rows act earlier:
the thesis's rule keeps 24 mm, the takeover 39 mm. All of these without the look-ahead rows
(``lookahead: []``); with them (the default, invariance.constraints.lookahead) the arm keeps 70 mm with the
thesis's rule as well.
"""
from __future__ import annotations

import pytest

from sim.experiment import Experiment
from sim.experiment_config import validate_experiment
from sim.sweep_config import load_sweep
from sim.sweep_scenarios import scenario

LABEL = "invariance + preparatory"


def _experiment(k: int, horizon, object_size: bool = True, lookahead=None) -> Experiment:
    data = dict(scenario(load_sweep("approach"), k).data)
    ctl = next(c for c in data["controllers"] if c["label"] == LABEL)
    if lookahead is not None:  # None: the default look-ahead rows (invariance.constraints.lookahead)
        ctl["invariance"]["lookahead"] = lookahead
    ctl["invariance"]["controller"]["prep_horizon"] = horizon
    ctl["invariance"]["controller"]["object_size"] = object_size
    data["controllers"] = [ctl]
    return Experiment.from_spec(validate_experiment(data))


def test_scenario_132_is_a_singular_approach_toward_cp3():
    s = scenario(load_sweep("approach"), 132)
    assert s.labels["approach"] == "singular" and s.labels["focus_point"] == "cp3"
    assert s.labels["robot"] == "modman6" and s.labels["speed"] > 0.7


@pytest.mark.slow
@pytest.mark.parametrize("horizon, object_size, lookahead, collides", [
    (0.0, False, [], True), ("auto", False, [], False), ("auto", True, [], False),
    (0.0, False, None, False), ("auto", False, None, False)])
def test_scenario_132_needs_the_preparatory_takeover(horizon, object_size, lookahead, collides):
    """With the thesis's rows (``lookahead: []``) the takeover decides it; with the look-ahead rows (the
    default) the arm keeps off with the thesis's one-step rule too (measured 70 mm)."""
    m = _experiment(132, horizon, object_size, lookahead).run().metrics[LABEL]
    assert m["collision"] is collides, m
    if not collides:
        assert m["min_distance"] > 0.03


@pytest.mark.parametrize("bad", [-0.1, "soon", "inf"])
def test_prep_horizon_is_checked_in_the_experiment_file(bad):
    from sim.experiment_config import ExperimentConfigError

    data = dict(scenario(load_sweep("approach"), 132).data)
    ctl = next(c for c in data["controllers"] if c["label"] == LABEL)
    ctl["invariance"]["controller"]["prep_horizon"] = bad
    with pytest.raises(ExperimentConfigError, match="prep_horizon"):
        validate_experiment(data)
