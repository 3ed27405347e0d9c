"""``invariance compile ROBOT``: the kernels built ahead of time into the cache, one-line errors with rc 2."""
import pytest

from invariance.cache import cache_dir
from sim.cli import main
from sim.precompile import compile_robot


def test_unknown_robot_is_one_line_with_suggestions(capsys):
    assert main(["compile", "indy8"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "did you mean indy7" in err[0]


def test_bad_point_counts_exit_2(capsys):
    with pytest.raises(SystemExit) as exc:
        main(["compile", "planar2", "--points", "0,x"])
    assert exc.value.code == 2


def test_compile_fills_the_cache_and_a_second_build_loads_it(tmp_path, monkeypatch, capsys):
    """planar2's experiments: every controller built; the second time nothing is compiled (no new file)."""
    monkeypatch.setenv("INVARIANCE_CACHE", str(tmp_path / "cache"))
    done = compile_robot("planar2")
    labels = {(e.source, e.controller) for e in done}
    assert {"planar2_singular", "planar2_nonsingular"} <= {s for s, _ in labels}
    libs = sorted(p.name for p in cache_dir().glob("inv_*.so"))
    assert libs
    assert main(["compile", "planar2", "--quiet"]) == 0
    assert sorted(p.name for p in cache_dir().glob("inv_*.so")) == libs
    assert "controllers of planar2 compiled" in capsys.readouterr().out
