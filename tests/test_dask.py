"""OMPL and hybrid runs on a standard Dask cluster, whose workers are daemonic (no child processes)."""

from __future__ import annotations

import pytest

import hybridplan as hp
from hybridplan.bench import run_suite

distributed = pytest.importorskip("dask.distributed")

pytestmark = [
    pytest.mark.slow,  # a process cluster takes a few seconds to start
    pytest.mark.skipif("rrtstar" not in hp.method_names(), reason="OMPL methods not registered"),
]


def _where_it_ran() -> tuple[bool, str, str | None]:
    import multiprocessing as mp

    res = hp.plan("yarpiz", "rrtconnect", seed=0, time_limit=0.2, optimality_gap=False)
    return mp.current_process().daemon, res.metrics["isolation"], res.metrics["isolation_reason"]


def test_ompl_and_hybrid_on_a_default_local_cluster(tmp_path):
    with distributed.LocalCluster(n_workers=1, threads_per_worker=1, processes=True, dashboard_address=None) as cluster, \
            distributed.Client(cluster) as client:
        rows = run_suite("yarpiz", ["rrtstar", "hybrid"], [0, 1], tmp_path / "out", executor=client,
                         method_options={"rrtstar": {"time_limit": 0.3}}, progress=False, reports=False)
        daemonic, isolation, reason = client.submit(_where_it_ran, pure=False).result(timeout=60)
    assert daemonic, "the default Dask worker was expected to be daemonic"
    assert isolation == "in-process" and "daemonic" in reason
    assert [(r["method"], r["seed"]) for r in rows] == [("rrtstar", 0), ("rrtstar", 1), ("hybrid", 0), ("hybrid", 1)]
    for row in rows:
        assert row["error"] == "", row["error"]
        assert row["status"] == "solved" and row["feasible"] and row["length"] > 0, row["message"]
    ompl_rows = [r for r in rows if r["method"] == "rrtstar"]
    assert all(r["time_solve"] <= 0.4 for r in ompl_rows)
    # one worker process, so the second OMPL run cannot have a fresh seed: the row says so
    assert any("not reproducible" in r["message"] for r in ompl_rows)
