"""Recorder: arrays and metrics.json hold exactly what was fed in, the CSV to 9 significant digits."""
from __future__ import annotations

import csv
import json

import numpy as np
import pytest

from sim.recorder import CSV_DIGITS, ParquetUnavailableError, Recorder


def _nine(x: float) -> float:
    """x as the CSV holds it: 9 significant digits."""
    return float(format(float(x), ".9g"))


def _fill(rec: Recorder, n: int = 50, seed: int = 0):
    rng = np.random.default_rng(seed)
    fed = []
    for k in range(n):
        t = k * 1e-3
        q, dq, u = rng.normal(size=3), rng.normal(size=3), rng.normal(size=3)
        d = {"ball": 0.3 - 0.01 * k, "box": 0.5 if k % 2 else np.inf}
        contacts = {"ball": d["ball"] <= 0.0, "box": False}
        p = {"tip": rng.normal(size=3)}
        info = {"V_r": float(k), "mu": rng.random(), "omega": np.array([0.1 * k, 0.2]),
                "active": [i for i in range(k % 3)], "state": "danger" if k > 40 else "safe"}
        ct = 1e-5 * (1 + k)
        rec.record(t, q, dq, u, distances=d, contacts=contacts, points=p, control_time=ct, info=info)
        fed.append(dict(t=t, q=q, dq=dq, u=u, d=d, p=p, info=info, ct=ct))
    return fed


def test_arrays_exactly_and_csv_to_nine_significant_digits(tmp_path):
    rec = Recorder(dt=1e-3)
    fed = _fill(rec)
    a = rec.arrays()
    np.testing.assert_array_equal(rec.matrix("q"), np.array([f["q"] for f in fed]))
    np.testing.assert_array_equal(a["u_2"], [f["u"][2] for f in fed])
    np.testing.assert_array_equal(a["d_box"], [f["d"]["box"] for f in fed])
    np.testing.assert_array_equal(a["omega_0"], [f["info"]["omega"][0] for f in fed])
    assert a["active"][5] == "0;1" and a["active"][3] == ""
    path = rec.to_csv(tmp_path / "ts.csv")
    with path.open() as f:
        rows = list(csv.DictReader(f))
    assert len(rows) == len(fed)
    assert list(rows[0]) == rec.columns
    assert CSV_DIGITS == 9
    for row, f in zip(rows, fed):
        assert float(row["t"]) == _nine(f["t"])
        assert [float(row[f"dq_{i}"]) for i in range(3)] == [_nine(x) for x in f["dq"]]
        assert float(row["d_ball"]) == _nine(f["d"]["ball"]) and float(row["d_box"]) == f["d"]["box"]  # inf too
        assert [float(row[f"p_tip_{x}"]) for x in "xyz"] == [_nine(x) for x in f["p"]["tip"]]
        assert float(row["mu"]) == pytest.approx(f["info"]["mu"], rel=5e-9, abs=0)
        assert float(row["control_time"]) == _nine(f["ct"])
        assert len(row["mu"].lstrip("-").replace(".", "").split("e")[0].lstrip("0")) <= 9  # no more digits
        assert row["state"] == f["info"]["state"]
        assert float(row["contact_ball"]) == float(f["d"]["ball"] <= 0)


def test_metrics_equal_the_fed_numbers(tmp_path):
    rec = Recorder(dt=1e-3)
    fed = _fill(rec)
    paths = rec.write(tmp_path / "out", danger_distance=0.1, emergency_distance=0.0,
                      danger_key="V_r", danger_level=30.0, emergency_level=45.0)
    m = json.loads(paths["metrics"].read_text())
    dball = np.array([f["d"]["ball"] for f in fed])  # 0.3 - 0.01 k, k = 0..49
    assert m["steps"] == 50 and m["dt"] == 1e-3 and m["duration"] == pytest.approx(0.05)
    assert m["min_distance"] == dball.min() and m["min_distance_object"] == "ball"
    assert m["min_distance_time"] == fed[49]["t"]
    assert m["collision"] is True
    assert m["first_contact_time"] == fed[30]["t"]  # first k with 0.3 - 0.01 k <= 0
    assert m["time_in_danger_distance"] == pytest.approx(np.count_nonzero(dball < 0.1) * 1e-3)
    assert m["time_in_emergency_distance"] == pytest.approx(np.count_nonzero(dball < 0.0) * 1e-3)
    assert m["time_in_danger"] == pytest.approx(20 * 1e-3)  # V_r = k >= 30
    assert m["time_in_emergency"] == pytest.approx(5 * 1e-3)  # k >= 45
    DQ = np.abs([f["dq"] for f in fed])
    assert m["max_joint_speed"] == DQ.max()
    assert m["max_joint_speed_joint"] == int(np.unravel_index(DQ.argmax(), DQ.shape)[1])
    ct = np.array([f["ct"] for f in fed])
    assert m["control_time_mean"] == pytest.approx(ct.mean(), rel=1e-15)
    assert m["control_time_p99"] == pytest.approx(np.percentile(ct, 99), rel=1e-15)
    assert m["control_time_max"] == ct.max()
    assert paths["csv"].is_file()


def test_metrics_without_objects_in_range_and_json_nulls(tmp_path):
    rec = Recorder()
    for k in range(10):
        rec.record(k * 0.002, [0.0], [0.1 * k], [0.0], distances={"ball": np.inf})
    m = rec.metrics()
    assert m["dt"] == 0.002 and m["min_distance"] == np.inf and m["collision"] is False
    assert m["max_joint_speed"] == pytest.approx(0.9)
    saved = json.loads(rec.write(tmp_path)["metrics"].read_text())
    assert saved["min_distance"] is None and saved["first_contact_time"] is None


def test_info_keys_may_not_clash_with_columns():
    rec = Recorder()
    with pytest.raises(ValueError, match="clash"):
        rec.record(0.0, [0.0], [0.0], [0.0], info={"t": 1.0})
    with pytest.raises(ValueError, match="clash"):
        rec.record(0.0, [0.0], [0.0], [0.0], info={"dq": np.array([1.0])})  # -> dq_0


def test_parquet_when_pyarrow_is_installed(tmp_path):
    pa = pytest.importorskip("pyarrow.parquet")
    rec = Recorder()
    _fill(rec, n=5)
    path = rec.to_parquet(tmp_path / "ts.parquet")
    table = pa.read_table(path)
    np.testing.assert_array_equal(table.column("q_0").to_numpy(), rec.arrays()["q_0"])  # float64, exact
    assert set(rec.write(tmp_path / "both", parquet=True)) == {"csv", "parquet", "metrics"}


def test_parquet_only_on_request_and_a_clear_error_without_pyarrow(tmp_path, monkeypatch):
    rec = Recorder()
    _fill(rec, n=5)
    assert set(rec.write(tmp_path / "default")) == {"csv", "metrics"}  # whatever is installed
    monkeypatch.setitem(__import__("sys").modules, "pyarrow", None)  # import pyarrow -> ImportError
    with pytest.raises(ParquetUnavailableError, match=r"pip install 'invariance\[parquet\]'"):
        rec.write(tmp_path / "asked", parquet=True)


def test_from_series_numbers_matrix_columns_and_writes_given_metrics(tmp_path):
    t = np.arange(4) * 0.01
    q = np.arange(8.0).reshape(4, 2) / 3
    rec = Recorder.from_series({"t": t, "q": q, "err": t**2, "ok": np.array([True, False, True, True])})
    assert rec.columns == ["t", "q_0", "q_1", "err", "ok"] and len(rec) == 4
    np.testing.assert_array_equal(rec.matrix("q"), q)
    paths = rec.write(tmp_path, metrics={"score": np.float64(0.5), "bad": float("nan"), "flags": np.array([1, 2])})
    assert json.loads(paths["metrics"].read_text()) == {"score": 0.5, "bad": None, "flags": [1, 2]}
    rows = list(csv.reader(paths["csv"].open()))
    assert rows[0] == rec.columns and rows[2] == ["0.01", "0.666666667", "1", "0.0001", "0"]
    with pytest.raises(ValueError, match="different lengths"):
        Recorder.from_series({"t": t, "q": q[:3]})


def test_from_csv_reads_the_csv_back(tmp_path):
    rec = Recorder(dt=1e-3)
    _fill(rec)
    path = rec.to_csv(tmp_path / "ts.csv")
    back = Recorder.from_csv(path, dt=1e-3)
    assert back.columns == rec.columns and len(back) == len(rec)
    a, b = rec.arrays(), back.arrays()
    for k in a:
        if a[k].dtype == object:  # text columns: "0;1", "" and "danger"/"safe"
            assert list(b[k]) == list(a[k]), k
        else:  # exactly the file's numbers: CSV_DIGITS significant digits, inf and NaN included
            written = np.array([float(format(x, f".{CSV_DIGITS}g")) for x in a[k]])
            np.testing.assert_array_equal(b[k], written)
            np.testing.assert_allclose(b[k], a[k], rtol=1e-8, atol=0)  # within the 9 digits of the truth
    assert back.to_csv(tmp_path / "again.csv").read_text() == path.read_text()


def test_from_csv_refuses_a_ragged_file(tmp_path):
    path = tmp_path / "bad.csv"
    path.write_text("t,q_0\n0.0,1.0\n0.001\n")
    with pytest.raises(ValueError, match=r"bad.csv:3: 1 cells, the header has 2"):
        Recorder.from_csv(path)
    (tmp_path / "empty.csv").write_text("")
    with pytest.raises(ValueError, match="empty file"):
        Recorder.from_csv(tmp_path / "empty.csv")
