"""Sweep throughput: simulated seconds per wall second per core, and the 1 -> 2 worker speed-up.

    python benchmarks/bench_sweep.py [--sweep smoke] [--scenarios 12] [--workers 1,2]

For each worker count, an embedded LocalCluster (one thread per worker) is started and warmed up
(each worker runs one scenario outside the measured set: imports, robots, λ1 suprema, kernels),
then the same scenarios 0..N-1 are run and timed from submission to the last result. Simulated
time = Σ over scenarios of duration × controllers. The speed-up is wall(1 worker) / wall(2
workers) of the same scenarios, measured in this one run; the last line extrapolates the wall
time of the whole sweep from the 2-worker rate.
"""
from __future__ import annotations

import argparse
import json
import os
import time


def measure(sweep, n: int, workers: int) -> dict:
    from dask.distributed import wait

    from sim.sweep_run import _client, scenario_rows

    js = json.dumps(sweep.data, sort_keys=True, default=str)
    client, cluster = _client(None, workers, 10.0)
    try:
        addrs = list(client.scheduler_info()["workers"])
        warm = [client.submit(scenario_rows, js, n + i, (), pure=False, workers=[a]) for i, a in enumerate(addrs)]
        wait(warm)
        t0 = time.perf_counter()
        futures = [client.submit(scenario_rows, js, k, (), pure=False) for k in range(n)]
        rows = [r for f in futures for r in f.result()]
        wall = time.perf_counter() - t0
    finally:
        client.close()
        cluster.close()
    errors = [r for r in rows if r.get("error")]
    labels = sweep.spec.labels()
    sim = sum(r["duration"] or 0.0 for r in rows if r["controller"] == labels[0]) * len(labels)
    return {"workers": workers, "wall": wall, "sim": sim, "rate_per_core": sim / wall / workers,
            "per_scenario": wall * workers / n, "errors": len(errors)}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--sweep", default="smoke")
    parser.add_argument("--scenarios", type=int, default=12)
    parser.add_argument("--workers", default="1,2")
    args = parser.parse_args()
    from sim.sweep_config import load_sweep

    sweep = load_sweep(args.sweep)
    n = min(args.scenarios, sweep.spec.scenarios - 4)
    print(f"sweep {sweep.name}: scenarios 0..{n - 1}, {len(sweep.spec.labels())} controllers, "
          f"{os.cpu_count()} cores, INVARIANCE_CACHE={os.environ.get('INVARIANCE_CACHE', '~/.cache/invariance')}")
    results = [measure(sweep, n, int(w)) for w in args.workers.split(",")]
    print(f"{'workers':>7} {'wall [s]':>9} {'simulated [s]':>13} {'sim s / wall s / core':>22} "
          f"{'core-s / scenario':>18} {'errors':>6}")
    for r in results:
        print(f"{r['workers']:>7} {r['wall']:9.1f} {r['sim']:13.1f} {r['rate_per_core']:22.3f} "
              f"{r['per_scenario']:18.2f} {r['errors']:>6}")
    if len(results) >= 2:
        print(f"speed-up {results[0]['workers']} -> {results[1]['workers']} workers: "
              f"{results[0]['wall'] / results[1]['wall']:.2f}x")
    last = results[-1]
    total = sweep.spec.scenarios * last["wall"] / n
    print(f"extrapolated: the {sweep.spec.scenarios} scenarios of {sweep.name} take {total / 60:.0f} min on "
          f"{last['workers']} worker(s) at this rate")


if __name__ == "__main__":
    main()
