"""The trajectory-optimization oracle of the random safe starts (tools/escape_oracle.py): its repulsive
rows are the constraint evaluator's, it finds the escape of a start the controller lost, and it finds
none where the object is too fast for any input within the bounds."""
import numpy as np

from invariance.objects import ObjectState

from ...tool_modules import load_tool


def _oracle(harness_cls=None, **kw):
    starts = load_tool("invariance_starts")
    oracle = load_tool("escape_oracle")
    h = (harness_cls or starts.Harness)(**kw)
    return h, oracle.EscapeOracle(h)


def test_symbolic_rows_are_the_evaluators():
    h, o = _oracle()
    rng = np.random.default_rng(5)
    for _ in range(10):
        q = (h.lo + h.hi) / 2 + (h.hi - h.lo) / 2 * rng.uniform(-0.9, 0.9, h.n)
        dq, xo, vo = rng.normal(size=h.n), rng.normal(size=3) * 0.5, rng.normal(size=3)
        vals = h.ev.evaluate(q, dq, [ObjectState(xo, vo)])
        y = np.asarray(o._y(q, dq, xo, vo)).ravel()
        real = (vals.kind == load_tool("invariance_starts").CART) & h.ev.real  # not the look-ahead copies' rows
        np.testing.assert_allclose(y, vals.y[real], rtol=1e-9, atol=1e-9)


def test_the_lost_start_107_has_an_escape_and_a_too_fast_object_none():
    h, o = _oracle()
    r = o.run(7, 107)
    assert r.escapable and r.replay_excess_r <= 1e-3 and r.replay_limit_excess <= 1e-6
    starts = load_tool("invariance_starts")

    class Fast(starts.Harness):
        """Start 107's arm, the object at 20 m/s from 2 m straight at the tool: 0.1 s, no escape."""

        def scenario(self, seed, k):
            q0, xo, vo, v, d0 = super().scenario(seed, k)
            e = -vo / np.linalg.norm(vo)
            x_tool = self.ev.motion.evaluate(q0, np.zeros(self.n)).positions[0]
            return q0, x_tool + 2.0 * e, -20.0 * e, 20.0, 2.0

    hf, of = _oracle(Fast)
    q0, xo, vo, _, _ = hf.scenario(7, 107)
    vals = hf.ev.evaluate(q0, np.zeros(hf.n), [ObjectState(xo, vo)])
    # a safe start: the object's own rows (the tool's definition; the path of its look-ahead copy runs
    # through the tool, so the copy's rows are out of the set)
    assert np.all(vals.y[(vals.kind == starts.CART) & hf.ev.real] < 0)
    r = of.run(7, 107)
    assert not r.escapable
