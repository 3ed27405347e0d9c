"""Build a constraint set and an invariance controller from a plain dict (for the YAML runner).

    cfg = {
        "points": [{"frame": "tool", "name": "tool"}, {"link": 4, "offset": [0, 0, 0.05]}],
        "n_objects": 1,
        "lookahead": [0.5],        # [s] the objects' look-ahead copies (invariance.constraints.lookahead); []: none
        "swept": True,             # the copies are the objects' paths up to each time (False: their end points)
        "constraints": [
            {"type": "danger_field", "k1": 0.05, "k2": 0.05, "gamma": 1.0, "threshold": 1.0,
             "points": "all", "objects": "all",
             "preparatory": {"k": 0.0, "lam_tar": 1.0, "threshold": 0.3, "weight": "kinematic"}},
            {"type": "joint_position_limits", "lower": [...], "upper": [...], "T": 0.1},
            {"type": "joint_velocity_limits", "vmax": [...]},
        ],
        "controller": {"solver": "osqp", "socp_solver": "analytic", "socp_radius": 20.0,
                       "accel_lower": -40, "accel_upper": 40, "use_preparatory": True},
        "nominal": {"type": "pd", "q_ref": [...], "kp": 4.0, "kd": 4.0},
    }
    ctl = controller_from_config(model, cfg)      # or constraint_set_from_config(model, cfg)

Danger-field types are the keys of :data:`invariance.constraints.danger_fields.FIELDS`; unknown keys raise
:class:`~invariance.errors.ConfigurationError` (a ValueError) naming the entry. A preparatory ``lam_tar``
is one number or one per control point (with ``body=``: one per link).

Whole-body mode (``body=`` a :class:`~invariance.measures.whole_body.WholeBody`): ``points`` is not used;
the set holds the L·K moving points of :mod:`invariance.control.whole_body_invariance`, each constrained
against its own object (an entry's ``objects`` selects the objects; ``points`` must be absent or "all").
"""
from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from invariance.constraints.constraint_set import ConstraintSet
from invariance.constraints.danger_fields import FIELDS
from invariance.constraints.joint_limits import joint_position_limits, joint_velocity_limits
from invariance.constraints.lookahead import DEFAULT_LOOKAHEAD, copies, lookahead_times, slots
from invariance.constraints.preparatory import PreparatoryConstraint
from invariance.control.invariance_control import InvarianceController, InvarianceSettings
from invariance.control.joint_box import JointLimits
from invariance.control.nominal import PDNominal
from invariance.control.whole_body_invariance import body_pairs, body_points, per_link
from invariance.errors import ConfigurationError
from invariance.measures.control_points import ControlPoint

if TYPE_CHECKING:  # coal is imported only for whole-body controllers
    from invariance.measures.whole_body import WholeBody

_SELECT = ("points", "objects", "preparatory", "type")


def constraint_set_from_config(model, cfg: dict, body: WholeBody | None = None) -> ConstraintSet:
    """The :class:`ConstraintSet` of a plain dict (module docstring; ``body``: whole-body mode); unknown
    types raise ConfigurationError."""
    K = int(cfg.get("n_objects", 1))
    taus = lookahead_times(cfg.get("lookahead", DEFAULT_LOOKAHEAD))
    S = slots(K, taus) if taus else K  # object slots: the objects and their look-ahead copies
    if body is None:
        pts = [ControlPoint(frame=p.get("frame"), link=p.get("link"), offset=tuple(p.get("offset", (0.0, 0.0, 0.0))),
                            name=p.get("name", p.get("frame") or f"link{p.get('link')}")) for p in cfg["points"]]
    else:
        pts = body_points(body, S)
    swept = cfg.get("swept")
    if swept is not None and not isinstance(swept, bool):
        raise ConfigurationError(f"swept must be true or false, got {swept!r}")
    cs = ConstraintSet(model, pts, K, lookahead=taus, swept=swept)
    for i, c in enumerate(cfg.get("constraints", [])):
        kind = c.get("type")
        args = {k: v for k, v in c.items() if k not in _SELECT}
        try:
            if kind in FIELDS:
                con = FIELDS[kind](**args)
                if body is None:
                    where = dict(points=c.get("points"), objects=c.get("objects"))
                else:
                    if c.get("points") not in (None, "all"):
                        raise ConfigurationError(f"constraints[{i}] ({kind}): points {c['points']!r} with whole_body: "
                                                 "every link is protected (leave points out)")
                    where = dict(pairs=body_pairs(body, S, copies(c.get("objects"), taus, K)))
                cs.add(con, **where)
                if c.get("preparatory"):
                    prep = dict(c["preparatory"])
                    lam = np.asarray(prep.pop("lam_tar", 1.0), float)
                    pc = PreparatoryConstraint(con, lam_tar=float(lam.max()) if lam.size else 1.0, **prep)
                    cs.add(pc, **where)
                    if lam.ndim:  # one value per control point (per link with body): per pair
                        per_point = _per_point(lam, body, S, len(pts), i)
                        cs.set_param(pc.name, lam_tar=per_point[cs.entries[-1].points])
            elif kind == "joint_position_limits":
                cs.add(joint_position_limits(**args))
            elif kind == "joint_velocity_limits":
                cs.add(joint_velocity_limits(**args))
            else:
                raise ConfigurationError(f"constraints[{i}]: unknown type {kind!r}; known: "
                                         f"{sorted(FIELDS) + ['joint_position_limits', 'joint_velocity_limits']}")
        except TypeError as exc:
            raise ConfigurationError(f"constraints[{i}] ({kind}): {exc}") from None
    return cs


def _per_point(lam: np.ndarray, body, K: int, P: int, i: int) -> np.ndarray:
    """λ_tar per control point (P,) from one value per point, or per link with ``body``."""
    count, what = (P, "control points") if body is None else (len(body.links), "links")
    if lam.ndim != 1 or lam.size != count:
        raise ConfigurationError(f"constraints[{i}].preparatory.lam_tar: {lam.size} values for {count} {what}; "
                                 "give one value or one per " + what[:-1])
    return lam if body is None else per_link(lam, body, K)


def controller_from_config(model, cfg: dict, compile: bool = True, body: WholeBody | None = None,
                           limits: JointLimits | None = None) -> InvarianceController:
    """The :class:`InvarianceController` of a plain dict (module docstring), with a PD nominal input;
    ``body``: whole-body mode (:mod:`invariance.control.whole_body_invariance`); ``limits``: the robot's
    joint limits, which narrow the input box every step (:mod:`invariance.control.joint_box`; setting
    ``controller.joint_limits: false`` ignores them)."""
    cs = constraint_set_from_config(model, cfg, body)
    ccfg = dict(cfg.get("controller", {}))
    settings = InvarianceSettings(**ccfg)
    ncfg = dict(cfg.get("nominal", {"type": "pd", "q_ref": np.zeros(model.nv)}))
    kind = ncfg.pop("type", "pd")
    if kind != "pd":
        raise ConfigurationError(f"nominal.type must be 'pd' (or build the controller with a callable), got {kind!r}")
    nominal = PDNominal(np.asarray(ncfg.pop("q_ref"), float), input=settings.input,
                        model=model if settings.input == "torque" else None, **ncfg)
    return InvarianceController(cs.build(compile=compile), nominal, settings, body=body, limits=limits)
