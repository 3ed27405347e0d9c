"""Controller from a plain dict (the runner's entry point)."""
import numpy as np
import pytest

from invariance.control.invariance_config import controller_from_config
from invariance.control.invariance_control import Mode
from invariance.objects import ObjectState

from .ic_helpers import robot_model


def test_controller_from_dict_runs_and_matches_structure():
    robot, model = robot_model("planar2")
    cfg = {
        "points": [{"frame": "tool", "name": "tool"}, {"link": 2, "offset": [0.5, 0, 0]}],
        "n_objects": 2,
        "constraints": [
            {"type": "danger_field", "k1": 0.05, "k2": 0.05, "gamma": 1.0, "threshold": 1.0,
             "preparatory": {"k": 0.0, "lam_tar": 1.0, "threshold": 0.3}},
            {"type": "safety_field", "k": 0.1, "points": ["tool"], "objects": [0]},
            {"type": "joint_position_limits", "lower": [-3, -3], "upper": [3, 3], "T": 0.1},
        ],
        "controller": {"solver": "osqp", "socp_radius": 20.0, "accel_lower": -40, "accel_upper": 40},
        "nominal": {"type": "pd", "q_ref": [0.3, 1.2], "kp": 4.0, "kd": 4.0},
    }
    ctl = controller_from_config(model, cfg)
    # every Cartesian row also for each object's look-ahead copy (the default, invariance.constraints.lookahead)
    assert ctl.ev.m == 2 * (4 + 4 + 1) + 4
    assert controller_from_config(model, {**cfg, "lookahead": []}).ev.m == 4 + 4 + 1 + 4
    u, info = ctl.step(np.array([0.3, 1.2]), np.zeros(2),
                       ObjectState.many(np.array([[2.0, 2.0, 0.0], [-2.0, 1.0, 0.0]])))
    assert info.mode == Mode.NOMINAL and np.allclose(u, 0.0)


def test_bad_config_names_the_entry():
    robot, model = robot_model("planar2")
    with pytest.raises(ValueError, match=r"constraints\[0\]"):
        controller_from_config(model, {"points": [{"frame": "tool"}],
                                       "constraints": [{"type": "danger_field", "kk": 1.0}]})
    with pytest.raises(ValueError, match="unknown type"):
        controller_from_config(model, {"points": [{"frame": "tool"}], "constraints": [{"type": "nope"}]})
