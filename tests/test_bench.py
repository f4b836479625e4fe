"""Benchmark suites (`hybridplan.bench`): rows equal direct `plan()` calls, every executor gives the
same rows, failures become rows, resuming adds nothing twice, and OMPL's own parser reads the logs."""

from __future__ import annotations

import csv
import json
import sqlite3
import subprocess
import sys
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import pytest

import hybridplan as hp
from hybridplan.datasets.builtin import builtin_json
from hybridplan.bench import build_specs, load_checkpoint, parse_seeds, resolve_scenarios, run_suite
from hybridplan.bench.cli import standalone_main
from hybridplan.bench.report import csv_columns
from hybridplan.bench.rows import BASE_COLUMNS, METRIC_COLUMNS
from hybridplan.bench.sources import split_sources
from hybridplan.errors import OptionsError, UnknownMethodError

SMALL = {"pso": {"n_particles": 10, "max_iter": 10}}
OPTS = {"pso": SMALL}

#: columns that do not depend on timing or on the process
DETERMINISTIC = ("scenario", "n_obstacles", "method", "options", "seed", "time_limit", "status", "feasible",
                 "length", "optimal_length", "gap_pct", "min_clearance", "max_curvature", "curvature_integral",
                 "max_turning_angle", "total_turning_angle", "iterations", "message", "error", "history")


def _det(rows):
    return [{k: r.get(k) for k in DETERMINISTIC} for r in rows]


@pytest.fixture(scope="module")
def pso_suite(tmp_path_factory):
    out = tmp_path_factory.mktemp("pso_suite")
    rows = run_suite("yarpiz", ["pso"], 2, out, method_options=OPTS, workers=2, progress=False)
    return out, rows


@pytest.mark.slow  # a local spawn pool: its workers import the package, seconds
def test_rows_equal_direct_plan_calls(pso_suite):
    out, rows = pso_suite
    assert [(r["scenario"], r["method"], r["seed"]) for r in rows] == [("yarpiz", "pso", 0), ("yarpiz", "pso", 1)]
    for row in rows:
        for col in BASE_COLUMNS + METRIC_COLUMNS + ("time_pso", "time_certify", "time_oracle", "history"):
            assert col in row, col
        direct = hp.plan("yarpiz", "pso", options=SMALL, seed=row["seed"])
        m = direct.metrics
        assert row["status"] == direct.status.value and row["feasible"] is direct.feasible
        assert row["length"] == direct.length
        assert row["optimal_length"] == m["optimal_length"] and row["gap_pct"] == m["gap_pct"]
        for col in ("min_clearance", "max_curvature", "curvature_integral", "max_turning_angle", "total_turning_angle"):
            assert row[col] == m[col], col
        assert row["iterations"] == m["iterations"] == 10
        assert row["history"] == {"best_cost": [float(c) for c in direct.history["best_cost"]]}
        assert row["message"] == direct.message and row["error"] == ""
        assert row["n_obstacles"] == len(hp.load_builtin("yarpiz").world.obstacles)
        assert json.loads(row["options"]) == SMALL
        assert set(k[5:] for k in row if k.startswith("time_") and k not in ("time_total", "time_limit",
                   "time_to_first_solution")) == set(direct.timings) - {"total"}
        assert all(row[f"time_{k}"] > 0 for k in ("total", "pso", "certify"))


@pytest.mark.slow  # a local spawn pool: its workers import the package, seconds
def test_output_files_hold_the_rows(pso_suite):
    out, rows = pso_suite
    data = json.loads((out / "results.json").read_text())
    assert data["rows"] == rows
    with (out / "results.csv").open() as fh:
        table = list(csv.DictReader(fh))
    assert list(table[0]) == csv_columns(rows) and "history" not in table[0]
    assert [float(t["length"]) for t in table] == [r["length"] for r in rows]
    assert [t["feasible"] for t in table] == ["true" if r["feasible"] else "false" for r in rows]
    summary = (out / "summary.md").read_text()
    assert "| yarpiz | pso | 2 |" in summary and "gap [%]" in summary
    for png in ("gap_by_method.png", "time_by_method.png"):
        assert (out / "plots" / png).read_bytes()[:4] == b"\x89PNG"


@pytest.mark.slow  # a Dask cluster, a thread pool and the local pool
def test_dask_and_thread_executors_give_the_local_rows(pso_suite, tmp_path):
    distributed = pytest.importorskip("dask.distributed")
    _, local = pso_suite
    with distributed.LocalCluster(n_workers=1, threads_per_worker=2, processes=False,
                                  dashboard_address=None) as cluster, distributed.Client(cluster) as client:
        via_dask = run_suite("yarpiz", ["pso"], 2, tmp_path / "dask", method_options=OPTS, executor=client,
                             progress=False)
    with ThreadPoolExecutor(2) as pool:
        via_threads = run_suite("yarpiz", ["pso"], 2, tmp_path / "threads", method_options=OPTS,
                                executor=pool, progress=False)
    assert _det(via_dask) == _det(local) == _det(via_threads)


@pytest.mark.slow  # a local spawn pool: its workers import the package, seconds
def test_failures_become_error_rows_and_the_suite_goes_on(tmp_path):
    folder = tmp_path / "worlds"
    folder.mkdir()
    (folder / "good.json").write_text(builtin_json("yarpiz"))
    (folder / "bad.json").write_text('{"name": "bad", "bounds": [0, 0, 1]}')
    rows = run_suite(folder, ["pso", "pso-bezier"], [0], tmp_path / "out", workers=2, progress=False,
                     method_options={"pso": OPTS["pso"], "pso-bezier": {"pso": {"n_particles": -1}}})
    by = {(r["scenario"], r["method"]): r for r in rows}
    assert len(rows) == 4
    good = by[("yarpiz", "pso")]
    assert good["error"] == "" and good["feasible"] and good["length"] > 0
    assert by[("yarpiz", "pso-bezier")]["error"].startswith("OptionsError: ")
    assert "n_particles" in by[("yarpiz", "pso-bezier")]["error"]
    for m in ("pso", "pso-bezier"):
        bad = by[("bad", m)]
        assert bad["status"] == "error" and bad["error"].startswith("ScenarioError: ")
        assert bad["feasible"] is False and bad["length"] is None and bad["n_obstacles"] is None
    assert "## Errors" in (tmp_path / "out" / "summary.md").read_text()


@pytest.mark.slow  # several local pools and seconds
def test_resume_adds_no_duplicates_and_recovers_an_interrupted_run(tmp_path):
    out = tmp_path / "out"
    first = run_suite("yarpiz", ["pso"], 2, out, method_options=OPTS, workers=1, progress=False)
    lines = (out / "runs.jsonl").read_text().splitlines()
    assert len(lines) == 2
    again = run_suite("yarpiz", ["pso"], 2, out, method_options=OPTS, workers=1, progress=False)
    assert again == first  # same rows (same worker, same times): nothing was run again
    assert (out / "runs.jsonl").read_text().splitlines() == lines
    # an interruption: one row kept, the next one torn mid-line
    (out / "runs.jsonl").write_text(lines[0] + "\n" + lines[1][: len(lines[1]) // 2])
    more = run_suite("yarpiz", ["pso"], 3, out, method_options=OPTS, workers=1, progress=False)
    assert [r["seed"] for r in more] == [0, 1, 2] and more[0] == first[0]
    assert _det(more[:2]) == _det(first)
    stored = load_checkpoint(out)
    assert sorted(r["seed"] for r in stored) == [0, 1, 2]
    assert len(json.loads((out / "results.json").read_text())["rows"]) == 3
    # other options are another key: run, not skipped
    other = run_suite("yarpiz", ["pso"], [0], out, method_options={"pso": {"pso": {"n_particles": 5, "max_iter": 5}}},
                      workers=1, progress=False)
    assert other[0]["iterations"] == 5 and len(load_checkpoint(out)) == 4


def _ompl_methods():
    names = hp.method_names()
    return ["rrtstar"] if "rrtstar" in names else []


@pytest.mark.slow  # several local pools and seconds
def test_ompl_log_is_read_by_ompl_benchmark_statistics(tmp_path):
    bs = pytest.importorskip("ompl._benchmark_statistics")
    methods = ["pso", "pso-spline"] + _ompl_methods()
    opts = {"pso": SMALL, "pso-spline": {"pso": SMALL["pso"]}}
    if _ompl_methods():
        opts["rrtstar"] = {"time_limit": 0.2}
    out = tmp_path / "out"
    rows = run_suite(["yarpiz", "random:10"], methods, 2, out, method_options=opts, workers=2, progress=False)
    logs = sorted((out / "ompl_benchmark").glob("*.log"))
    assert len(logs) == 2  # one experiment (file) per scenario
    db = tmp_path / "check.db"
    bs.readBenchmarkLog(str(db), [str(p) for p in logs], False)
    con = sqlite3.connect(db)
    assert con.execute("SELECT COUNT(*) FROM runs").fetchone()[0] == len(rows) == 2 * 2 * len(methods)
    assert sorted(n for (n,) in con.execute("SELECT name FROM experiments")) == ["random-10-s0", "yarpiz"]
    assert {n for (n,) in con.execute("SELECT name FROM plannerConfigs")} == {f"hybridplan_{m}" for m in methods}
    solved = con.execute("SELECT SUM(solved) FROM runs").fetchone()[0]
    assert solved == sum(r["feasible"] for r in rows)
    lengths = sorted(x for (x,) in con.execute("SELECT solution_length FROM runs") if x is not None)
    assert lengths == sorted(r["length"] for r in rows if r["length"] is not None)
    assert con.execute("SELECT COUNT(*) FROM progress").fetchone()[0] >= len(rows)
    status = dict(con.execute("SELECT value, description FROM enums WHERE name='status'"))
    assert status[6] == "Exact solution"
    con.close()
    # the suite's own database, and OMPL's command-line script
    con = sqlite3.connect(out / "ompl_benchmark.db")
    assert con.execute("SELECT COUNT(*) FROM runs").fetchone()[0] == len(rows)
    con.close()
    script = Path(sys.executable).with_name("ompl_benchmark_statistics")
    if script.exists():
        db2 = tmp_path / "cli.db"
        subprocess.run([str(script), *map(str, logs), "-d", str(db2)], check=True, capture_output=True)
        con = sqlite3.connect(db2)
        assert con.execute("SELECT COUNT(*) FROM runs").fetchone()[0] == len(rows)
        con.close()


@pytest.mark.slow  # child processes, ~4 s
@pytest.mark.skipif("rrtstar" not in hp.method_names(), reason="OMPL methods not registered")
def test_seeded_ompl_runs_are_reproducible_in_the_pool(tmp_path):
    # OMPL's seed acts once per process. max_iterations makes RRT* independent of machine speed.
    # isolation="process" (default): the method starts a fresh process per plan; isolation="none":
    # the suite sends each run to a fresh worker (max_tasks_per_child=1), even with one worker.
    base = {"max_iterations": 300, "time_limit": 5.0}
    isolated = run_suite("yarpiz", ["rrtstar"], [3, 4], tmp_path / "a", method_options={"rrtstar": base},
                         workers=1, progress=False)
    inline = run_suite("yarpiz", ["rrtstar"], [3, 4], tmp_path / "b",
                       method_options={"rrtstar": {**base, "isolation": "none"}}, workers=1, progress=False)
    assert all(r["error"] == "" and r["length"] is not None for r in isolated + inline)
    assert [r["length"] for r in isolated] == [r["length"] for r in inline]
    assert isolated[0]["length"] != isolated[1]["length"]
    assert inline[0]["worker"] != inline[1]["worker"]


def test_sources_and_seeds():
    assert split_sources(["yarpiz,random:10,20@3,seed-env1", "scaling"]) == [
        "yarpiz", "random:10,20@3", "seed-env1", "scaling"]
    entries = resolve_scenarios("random:10,20@2")
    assert [(e.label, e.n_obstacles) for e in entries] == [
        ("random-10-s0", 10), ("random-10-s1", 10), ("random-20-s0", 20), ("random-20-s1", 20)]
    assert [e.n_obstacles for e in resolve_scenarios("scaling")] == [10, 30, 100, 300, 1000]
    assert [e.label for e in resolve_scenarios("builtins yarpiz")] == list(hp.builtin_names())
    assert parse_seeds(3) == [0, 1, 2] and parse_seeds("4:6") == [4, 5] and parse_seeds("7,1,7") == [7, 1]
    with pytest.raises(OptionsError):
        resolve_scenarios("no-such-world")
    with pytest.raises(OptionsError):
        parse_seeds(0)
    with pytest.raises(UnknownMethodError):
        build_specs("yarpiz", ["no-such-method"], 1)
    with pytest.raises(OptionsError):
        build_specs("yarpiz", ["pso"], 1, method_options={"rrtstar": {}})
    specs = build_specs("yarpiz,seed-env1", "pso,pso-spline", 2, time_limit=3)
    assert len(specs) == 8 and len({s.key for s in specs}) == 8 and specs[0].time_limit == 3.0


@pytest.mark.slow  # a local spawn pool: its workers import the package, seconds
def test_cli(tmp_path, capsys):
    out = tmp_path / "cli"
    args = ["--scenarios", "yarpiz", "--methods", "pso", "--seeds", "1", "--out", str(out),
            "--options", json.dumps(OPTS), "--workers", "1"]
    assert standalone_main(args) == 0
    assert "1 runs (1 certified feasible, 0 errors)" in capsys.readouterr().out
    assert standalone_main(args) == 0 and len(load_checkpoint(out)) == 1
    assert standalone_main(["--scenarios", "yarpiz", "--methods", "pso", "--out", str(out), "--options", "{bad"]) == 2
    assert standalone_main(["--scenarios", "nowhere", "--methods", "pso", "--out", str(out)]) == 2
