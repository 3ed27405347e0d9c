"""The look-ahead rows (invariance.constraints.lookahead): the predicted copy of an object, the rows of a set
with a look-ahead equal those of a set holding the copy as an object of its own, the copy's rows are
exact output linearizations (5.1.10) of an object that moves as predicted (finite differences), the
controller reports the real objects' rows, bad look-ahead times are refused by name, and the failure
class of the random safe starts that the look-ahead mends."""
import numpy as np
import pytest

from invariance.constraints.constraint_set import ConstraintSet
from invariance.constraints.danger_fields import kinetostatic_danger_field
from invariance.constraints.lookahead import copies, expand, lookahead_times, predicted
from invariance.constraints.preparatory import PreparatoryConstraint
from invariance.errors import ConfigurationError
from invariance.measures.control_points import ControlPoint
from invariance.objects import ObjectState

from .ic_helpers import robot_model

PTS = [ControlPoint(frame="tool", name="tool"), ControlPoint(link=4, name="l4")]


def _set(model, K, lookahead=(), objects=None, points=PTS, swept=False):
    df = kinetostatic_danger_field(k1=0.15, k2=0.05, gamma=1.0, eps=1e-3, threshold=1.0)
    cs = ConstraintSet(model, points, K, lookahead=lookahead, swept=swept).add(df, objects=objects)
    cs.add(PreparatoryConstraint(df, lam_tar=1.0, threshold=0.3), objects=objects)
    return cs


def test_the_copy_is_the_object_at_t_plus_tau():
    o = ObjectState([0.1, 0.2, 0.3], [1.0, -2.0, 0.5], [0.2, 0.0, -1.0], radius=0.05, name="ball")
    c = predicted(o, 0.4)
    np.testing.assert_allclose(c.position, o.position + 0.4 * o.velocity + 0.08 * o.acceleration)
    np.testing.assert_allclose(c.velocity, o.velocity + 0.4 * o.acceleration)
    np.testing.assert_allclose(c.acceleration, o.acceleration)
    assert c.radius == 0.05 and c.name == "ball+0.4s"
    a, b = ObjectState([0, 0, 1.0], [1.0, 0, 0]), ObjectState([0, 1.0, 0])
    slots = expand([a, b], (0.2, 0.5), 2)  # slot K (i + 1) + k: object k at τ_i
    assert len(slots) == 6 and slots[0] is a and slots[1] is b
    np.testing.assert_allclose(slots[4].position, [0.5, 0, 1.0])
    np.testing.assert_allclose(slots[3].position, b.position)
    assert expand([], (0.2,), 1) == [] and expand(None, (0.2,), 1) == []
    assert copies([1], (0.2, 0.5), 2) == [1, 3, 5] and copies("all", (0.2,), 2) == [0, 1, 2, 3]


@pytest.mark.parametrize("compile", [True, False])
def test_rows_of_a_copy_are_those_of_an_object_at_the_predicted_state(compile):
    """A set for one object with look-ahead τ = 0.3 s equals, row by row, a set for two objects whose
    second is the first at t + τ; the rows are marked as the copy's (``real``)."""
    _, model = robot_model("indy7")
    ev = _set(model, 1, (0.3,)).build(compile=compile)  # point copies (swept=False)
    ref = _set(model, 2).build(compile=compile)
    assert ev.cset.n_objects == 2 and ev.cset.n_real == 1 and ev.m == ref.m == 8
    assert ev.real.tolist() == [True, False] * 4  # rows (point, slot) (0, 0) (0, 1) (1, 0) (1, 1), danger then prep
    rng = np.random.default_rng(2)
    for _ in range(10):
        q, dq = rng.uniform(-2, 2, 6), rng.normal(size=6)
        o = ObjectState(rng.normal(size=3) * 0.4, rng.normal(size=3), rng.normal(size=3))
        a = ev.evaluate(q, dq, [o])
        b = ref.evaluate(q, dq, [o, predicted(o, 0.3)])
        for x, y in ((a.y, b.y), (a.A, b.A), (a.b, b.b)):
            np.testing.assert_allclose(x, y, rtol=1e-12, atol=1e-12)
        assert not np.allclose(a.y[0], a.y[1])


@pytest.mark.parametrize("swept", [False, True])
def test_copy_rows_are_exact_output_linearizations(swept):
    """ẏ = A U - b of a copy's row, point or swept, against the finite difference of y along q̈ = U, the
    object moving with constant acceleration (the copy then moves as predicted)."""
    _, model = robot_model("indy7")
    ev = _set(model, 1, (0.4,), swept=swept).build()
    rng = np.random.default_rng(4)
    h = 1e-6
    for _ in range(10):
        q, dq, U = rng.uniform(-2, 2, 6), rng.normal(size=6), rng.normal(size=6) * 3
        x0, v0, a0 = rng.normal(size=3) * 0.5, rng.normal(size=3), rng.normal(size=3)

        def y(t):
            o = ObjectState(x0 + v0 * t + 0.5 * a0 * t * t, v0 + a0 * t, a0)
            return ev.evaluate(q + dq * t + 0.5 * U * t * t, dq + U * t, [o]).y

        vals = ev.evaluate(q, dq, [ObjectState(x0, v0, a0)])
        fd = (y(h) - y(-h)) / (2 * h)
        copy = ~ev.real & (ev.kind == 0)
        np.testing.assert_allclose((vals.A @ U - vals.b)[copy], fd[copy], rtol=1e-5, atol=1e-5)
        if swept:  # the preparatory rows of the path too (their λ1, u1 are the point's, exact rates)
            np.testing.assert_allclose((vals.A @ U - vals.b)[~ev.real], fd[~ev.real], rtol=1e-5, atol=1e-5)


def test_objects_selection_takes_the_copies_along():
    _, model = robot_model("indy7")
    ev = _set(model, 2, (0.3,), objects=[1]).build(compile=False)
    assert sorted({r.object for r in ev.rows}) == [1, 3]  # object 1 and its copy (slot K + 1)
    assert ev.real.tolist() == [r.object == 1 for r in ev.rows]


def test_bad_lookahead_times_are_refused_by_name():
    assert lookahead_times(None) == () and lookahead_times([0.2, 0.5]) == (0.2, 0.5)
    for bad, word in (([0.0], "positive"), ([-1.0], "positive"), ([float("nan")], "positive"),
                      ([0.3, 0.3], "distinct"), ("soon", "seconds")):
        with pytest.raises(ConfigurationError, match=word):
            lookahead_times(bad)


def test_experiment_files_check_the_lookahead():
    from sim.experiment_config import InvarianceSpec

    assert InvarianceSpec(lookahead=[0.4]).lookahead == [0.4]
    for bad in ([0.0], [0.4, 0.4], [1e6]):
        with pytest.raises(ValueError, match="lookahead"):
            InvarianceSpec(lookahead=bad)


def test_controller_reports_the_real_objects_rows():
    """y_r of the recorded step is the object's own row; the copy's is y_r_ahead."""
    from invariance.control.invariance_control import InvarianceController, InvarianceSettings
    from invariance.control.nominal import PDNominal

    _, model = robot_model("indy7")
    ev = _set(model, 1, (0.4,), points=PTS[:1]).build()
    q = np.array([0.0, -0.5, 1.0, 0.0, 0.8, 0.0])
    ctl = InvarianceController(ev, PDNominal(q), InvarianceSettings(accel_lower=-40.0, accel_upper=40.0))
    tool = ev.motion.evaluate(q, np.zeros(6)).positions[0]
    o = ObjectState(tool + [0.6, 0.0, 0.0], [-1.0, 0.0, 0.0])  # the copy 0.2 m from the tool, the object 0.6
    u, info = ctl.step(q, np.zeros(6), [o], 0.0)
    rec = info.record()
    assert rec["y_r"] == pytest.approx(info.y[0]) and rec["y_r_ahead"] == pytest.approx(info.y[1])
    assert rec["y_r"] < 0 < rec["y_r_ahead"]  # the object is outside its row, its copy is not
    assert info.mode.value != "nominal"  # the copy's row acts now


def test_lookahead_keeps_a_start_that_flees_along_the_line():
    """The failure class of the random safe starts (README): start 21 of seed 7 leaves the set without
    the look-ahead (the arm flees along the ball's line into its joint limits) and stays within 1e-3
    with it."""
    from ..tool_modules import load_tool

    Harness = load_tool("invariance_starts").Harness
    on = Harness().run(7, 21)
    off = Harness(lookahead=[]).run(7, 21)
    assert off.excess_r > 0.1
    assert on.excess_r <= 1e-3


def test_copies_give_way_to_the_real_rows(tmp_path):
    """Scenario 1 of the shipped reference sweep (indy7, a ball crossing at 1.35 m/s, seen 25 ms late):
    at its first sighting the copy 0.4 s ahead lies on the arm (its rows 100-250 above the threshold)
    and the rows exclude each other. The least-violation QP of all rows then followed the copy and the
    ball hit the arm (-11 mm); solved again on the real rows alone (flag ``lookahead_yields``), the
    whole-body controller keeps 0.12 m, as without the look-ahead."""
    import yaml

    from sim.experiment import Experiment
    from sim.sweep_config import load_sweep
    from sim.sweep_run import export_scenario

    path = export_scenario(load_sweep("approach"), 1, tmp_path / "s1.yaml")
    data = yaml.safe_load(path.read_text())
    data["controllers"] = [c for c in data["controllers"] if c["label"] == "invariance + preparatory (whole body)"]
    path.write_text(yaml.safe_dump(data))
    res = Experiment.load(path).run()
    series = res.series["invariance + preparatory (whole body)"]
    assert res.metrics["invariance + preparatory (whole body)"]["min_distance"] > 0.1
    assert "lookahead_yields" in " ".join(str(f) for f in series["flags"])


def _segment_point(p, x, d):
    s = np.clip((p - x) @ d / (d @ d), 0.0, 1.0)
    return x + s * d, s


@pytest.mark.parametrize("compile,kernel", [(True, True), (False, True), (True, False)])
def test_swept_rows_are_those_of_an_object_at_the_paths_nearest_point(compile, kernel):
    """A swept copy's rows (lookahead.tube_function) equal, in value, a set holding an object at the
    point of the segment x .. x + ẋτ + ½ẍτ² nearest to each control point, moving along the segment's
    normal only (inside the segment: the perpendicular from the path; beyond its end: the point copy;
    behind the object: the object); the kernel, the numpy point motion and the uncompiled graph agree."""
    _, model = robot_model("indy7")
    tau = 0.4
    ev = _set(model, 1, (tau,), swept=True).build(compile=compile, kernel=kernel)
    ref_pts = [_set(model, 1, points=[p]).build() for p in PTS]
    rng = np.random.default_rng(5)
    seen = set()
    for _ in range(30):
        q, dq = rng.uniform(-2, 2, 6), rng.normal(size=6)
        o = ObjectState(rng.normal(size=3) * 0.4, rng.normal(size=3) * 1.5)  # no acceleration: a straight path
        vals = ev.evaluate(q, dq, [o])
        pos = vals.motion.positions
        d = o.velocity * tau
        for i, ref in enumerate(ref_pts):
            c, s = _segment_point(pos[i], o.position, d)
            seen.add("inside" if 0 < s < 1 else "end" if s == 1 else "behind")
            u = d / np.linalg.norm(d)
            # the nearest point moves with the object, and along the path with the point (only the normal counts)
            vel = o.velocity if s in (0.0, 1.0) else u * (u @ ref.evaluate(q, dq, [o]).motion.velocities[0])
            y_ref = ref.evaluate(q, dq, [ObjectState(c, vel)]).y
            rows = [j for j, r in enumerate(ev.rows) if r.point == i and r.object == 1]
            np.testing.assert_allclose(vals.y[rows], y_ref, rtol=1e-8, atol=1e-9)  # σ regularized by SEGMENT_EPS
    assert seen == {"inside", "end", "behind"}


def test_swept_rows_on_the_path_are_finite():
    """A ball aimed at the point (the point on its path): the swept copy's perpendicular is taken
    SURFACE_FLOOR long, so its rows are finite and out of the set instead of k/0."""
    from invariance.constraints.clearance import SURFACE_FLOOR

    _, model = robot_model("indy7")
    ev = _set(model, 1, (0.4,), points=PTS[:1], swept=True).build()
    q = np.array([0.0, -0.5, 1.0, 0.0, 0.8, 0.0])
    tool = ev.motion.evaluate(q, np.zeros(6)).positions[0]
    o = ObjectState(tool + [0.6, 0.0, 0.0], [-2.0, 0.0, 0.0])  # the tool 0.6 m ahead on its line, 0.8 m path
    vals = ev.evaluate(q, np.zeros(6), [o])
    assert np.isfinite(vals.y).all() and np.isfinite(vals.A).all() and np.isfinite(vals.b).all()
    assert vals.y[1] > 0 and vals.y[0] < 0  # the path is on the tool, the ball is not yet
    # at rest (ẋ_t = 0, ‖ẋ_t‖_ε = ε): k1/F + k2 γ ε/F² - threshold
    assert vals.y[1] == pytest.approx(0.15 / SURFACE_FLOOR + 0.05 * 1e-3 / SURFACE_FLOOR**2 - 1.0, rel=1e-6)
