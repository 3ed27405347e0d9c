"""Progress on stderr: tqdm bars on a terminal, sparse lines otherwise, nothing with quiet."""
import io

from sim.progress import Progress


def _run(p: Progress, label="ctrl", n=1000, every=100):
    for k in range(every, n + 1, every):
        p(label, k, n, k * 1e-3)


def test_log_lines_are_sparse_with_eta():
    out = io.StringIO()
    with Progress(stream=out) as p:  # a StringIO is no terminal: lines
        assert not p.bars
        _run(p)
        _run(p, "other")
    lines = out.getvalue().splitlines()
    assert len(lines) == 8  # 25, 50, 75 % and the end, per label
    assert lines[0].startswith("  [ctrl]  30%  t = 0.300 s") and "ETA" in lines[0]
    assert lines[3].startswith("  [ctrl] 100%  t = 1.000 s") and "ETA" not in lines[3]
    assert "\r" not in out.getvalue()


def test_the_same_label_again_starts_afresh():
    out = io.StringIO()
    p = Progress(stream=out)
    _run(p)
    _run(p)  # the next experiment's controller of the same name
    assert len(out.getvalue().splitlines()) == 8


def test_quiet_prints_nothing():
    out = io.StringIO()
    with Progress(quiet=True, stream=out, bars=True) as p:
        _run(p)
        p.task("exp", 2)
    assert out.getvalue() == ""


def test_bars_on_a_terminal_show_rate_and_remaining_time():
    out = io.StringIO()
    with Progress(stream=out, bars=True) as p:
        _run(p)
    text = out.getvalue()
    assert "ctrl: 100%" in text and "1000/1000" in text and "t = 1.000 s" in text
    assert "<" in text  # tqdm's [elapsed<remaining, rate]


def test_outer_items_in_a_log():
    out = io.StringIO()
    p = Progress(stream=out)
    p.task("first", 2)
    p.task("second", 2)
    assert out.getvalue().splitlines()[0] == "[1/2] first"
    assert out.getvalue().splitlines()[1].startswith("[2/2] second, ETA ")


def test_outer_items_on_a_terminal_count_the_finished_ones():
    out = io.StringIO()
    with Progress(stream=out, bars=True) as p:
        p.task("first", 3)
        p.task("second", 3)
        assert p._outer is not None and p._outer.done == 1
    assert "3/3" in out.getvalue()  # closed complete


def test_counter_in_a_log_prints_every_n_items_with_eta_and_status():
    from sim.progress import Counter

    out = io.StringIO()
    c = Counter("sweep s", 10, unit="scenario", initial=2, log_every=4, stream=out)
    for k in range(8):
        c.advance(1, f"collisions: a {k}")
    lines = out.getvalue().splitlines()
    assert lines[0].startswith("sweep s: 3/10 scenarios, ETA ") and lines[0].endswith("; collisions: a 0")
    assert [ln.split(":")[1].split()[0] for ln in lines] == ["3/10", "7/10", "10/10"]
    assert "ETA" not in lines[-1]


def test_counter_bar_resumes_at_initial():
    from sim.progress import Counter

    out = io.StringIO()
    with Counter("sweep s", 10, unit="scenario", initial=4, stream=out, bars=True) as c:
        c.advance(1, "collisions: a 1")
    text = out.getvalue()
    assert "5/10" in text and "collisions: a 1" in text
