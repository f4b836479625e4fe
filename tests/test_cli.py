"""The command line through ``hybridplan.cli.main`` (always with ``--method pso``)."""

import json

import numpy as np
import pytest
from scipy.interpolate import BSpline

from hybridplan.datasets.builtin import builtin_names, load_builtin
from hybridplan.cli import main
from hybridplan.scenario import Scenario

PNG_MAGIC = b"\x89PNG\r\n\x1a\n"
REQUIRED = ("scenario", "method", "feasible", "length", "path", "timings", "control_points", "degree", "knots", "seed")


def run(argv):
    """Exit code of the CLI, whether main returns it or argparse raises SystemExit."""
    try:
        return main(argv)
    except SystemExit as exc:
        return exc.code


def test_plan_writes_result_and_pngs(tmp_path, capsys):
    out, plot, conv = tmp_path / "r.json", tmp_path / "p.png", tmp_path / "c.png"
    code = run(["plan", "yarpiz", "--method", "pso", "--seed", "0", "--out", str(out),
                "--plot", str(plot), "--convergence", str(conv)])
    captured = capsys.readouterr()
    res = json.loads(out.read_text())
    assert code in (0, 1)
    assert code == (0 if res["feasible"] else 1)
    for k in REQUIRED:
        assert k in res, k
    assert res["scenario"] == "yarpiz" and res["method"] == "pso" and res["seed"] == 0
    assert "total" in res["timings"]
    path = np.asarray(res["path"])
    assert len(path) >= 200
    np.testing.assert_allclose(path[0], [0.0, 0.0], atol=1e-12)
    np.testing.assert_allclose(path[-1], [4.0, 6.0], atol=1e-12)
    k, t = res["degree"], np.asarray(res["knots"])
    np.testing.assert_allclose(BSpline(t, np.asarray(res["control_points"]), k)(np.linspace(t[k], t[-k - 1], len(path))),
                               path, atol=1e-9)
    for f in (plot, conv):
        data = f.read_bytes()
        assert data[:8] == PNG_MAGIC and len(data) > 1000
    # the summary line goes to stdout
    assert "yarpiz" in captured.out and "pso" in captured.out
    assert captured.err == ""
    # the same seed on the CLI gives the same path
    out2 = tmp_path / "r2.json"
    assert run(["plan", "yarpiz", "--method", "pso", "--seed", "0", "--out", str(out2)]) == code
    assert json.loads(out2.read_text())["path"] == res["path"]


def test_plan_scenario_file_and_options(tmp_path, capsys):
    f = tmp_path / "s.json"
    f.write_text(json.dumps(load_builtin("seed-env1").to_dict()))
    out = tmp_path / "r.json"
    code = run(["plan", str(f), "--method", "pso", "--seed", "1", "--out", str(out),
                "--options", '{"pso": {"n_particles": 20, "max_iter": 30}}'])
    res = json.loads(out.read_text())
    assert code == (0 if res["feasible"] else 1)
    assert res["scenario"] == "seed-env1"
    assert res["metrics"]["iterations"] == 30
    assert res["metrics"]["evaluations"] == 20 * 31


def test_scenarios_lists_builtins(capsys):
    assert run(["scenarios"]) == 0
    out = capsys.readouterr().out
    for name in builtin_names():
        assert name in out
    assert len(out.strip().splitlines()) == len(builtin_names())


@pytest.mark.parametrize("name", ["seed-env1", "yarpiz"])
def test_scenarios_show(name, capsys):
    assert run(["scenarios", "--show", name]) == 0
    out = capsys.readouterr().out
    assert Scenario.from_dict(json.loads(out)) == load_builtin(name)


def test_methods_lists_pso(capsys):
    assert run(["methods"]) == 0
    names = [line.split()[0] for line in capsys.readouterr().out.strip().splitlines()]
    for m in ("pso", "pso-bezier", "pso-spline", "dms-pso"):
        assert m in names


BAD = [
    (["plan", "no-such-scenario", "--method", "pso", "--seed", "0"], "no-such-scenario"),
    (["plan", "missing.json", "--method", "pso", "--seed", "0"], "missing.json"),
    (["plan", "yarpiz", "--method", "no-such-method", "--seed", "0"], "no-such-method"),
    (["plan", "yarpiz", "--method", "pso", "--seed", "0", "--options", "{bad json"], "--options"),
    (["plan", "yarpiz", "--method", "pso", "--seed", "0", "--options", '{"bogus": 1}'], "bogus"),
    (["plan", "yarpiz", "--method", "pso", "--seed", "0", "--options", '{"pso": {"bogus": 1}}'], "pso.bogus"),
    (["plan", "yarpiz", "--method", "pso", "--seed", "0", "--options", '{"pso": {"n_particles": 0}}'], "pso.n_particles"),
    (["plan", "yarpiz", "--method", "pso", "--seed", "0", "--options", "[1, 2]"], "options"),
    (["plan", "yarpiz", "--method", "pso", "--seed", "-3"], "seed"),
    (["plan", "yarpiz", "--method", "pso", "--seed", "0", "--time-limit", "-1"], "time_limit"),
    (["plan", "yarpiz", "--method", "pso", "--seed", "zero"], "--seed"),
    (["scenarios", "--show", "no-such-scenario"], "no-such-scenario"),
    (["plan", "yarpiz", "--method", "pso", "--seed", "0", "--start-heading", "nan"], "start_heading"),
    (["plan", "yarpiz", "--method", "pso", "--seed", "0", "--start-heading", "east"], "--start-heading"),
    (["plan", "yarpiz", "--method", "pso", "--seed", "0", "--goal-heading=-inf"], "goal_heading"),
    (["plan", "yarpiz", "--method", "pso", "--seed", "0", "--goal-heading", "1e999"], "goal_heading"),
    (["plan", "yarpiz", "--method", "pso", "--seed", "0", "--goal-heading", "true"], "--goal-heading"),
    (["plan", "yarpiz", "--method", "pso", "--seed", "0", "--goal-heading"], "--goal-heading"),
    (["frobnicate"], "frobnicate"),
]


@pytest.mark.parametrize("argv,needle", BAD, ids=[b[1] for b in BAD])
def test_bad_input_exit_2_one_line(argv, needle, capsys, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    code = run(argv)
    captured = capsys.readouterr()
    assert code == 2
    err = captured.err.strip()
    assert err, "no message on stderr"
    assert "\n" not in err, f"more than one line: {err!r}"
    assert "Traceback" not in captured.err
    assert needle in err, f"{needle!r} not named in {err!r}"


def test_invalid_scenario_file_names_key(tmp_path, capsys):
    d = load_builtin("yarpiz").to_dict()
    d["obstacles"][1]["radius"] = -1.0
    f = tmp_path / "bad.json"
    f.write_text(json.dumps(d))
    assert run(["plan", str(f), "--method", "pso", "--seed", "0"]) == 2
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and "obstacles[1].radius" in err


def test_object_point_in_scenario_file_exit_2(tmp_path, capsys):
    # a JSON object where formats.md wants [x, y] is bad input: exit 2 with one line, no traceback
    d = load_builtin("yarpiz").to_dict()
    d["start"] = {"x": 0.0, "y": 0.0}
    f = tmp_path / "obj.json"
    f.write_text(json.dumps(d))
    assert run(["plan", str(f), "--method", "pso", "--seed", "0"]) == 2
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and "start" in err


def test_nan_scenario_file_exit_2(tmp_path, capsys):
    f = tmp_path / "nan.json"
    f.write_text(json.dumps(load_builtin("yarpiz").to_dict()).replace('"clearance": 0.0', '"clearance": NaN'))
    assert run(["plan", str(f), "--method", "pso", "--seed", "0"]) == 2
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and "Traceback" not in err and "clearance" in err and "nan" in err.lower()


def test_debug_shows_the_exception(capsys):
    from hybridplan.errors import ScenarioError

    with pytest.raises(ScenarioError):
        main(["plan", "no-such-scenario", "--method", "pso", "--seed", "0", "--debug"])


# --------------------------------------------------------------------------------------------
# headings: --start-heading / --goal-heading, and `scenarios` shows them


def _capture_plan(monkeypatch):
    """Replace plan() by a recorder of the scenario it is given (the CLI imports it when run)."""
    import hybridplan.planner as planner

    seen = []
    real = planner.plan

    def fake(scenario, method, **kw):
        seen.append(scenario)
        return real(scenario, "graph", optimality_gap=False)

    monkeypatch.setattr(planner, "plan", fake)
    return seen


def test_plan_heading_flags_override_the_scenario(tmp_path, capsys, monkeypatch):
    import math

    seen = _capture_plan(monkeypatch)
    d = load_builtin("yarpiz").to_dict()
    d["start_heading"], d["goal_heading"] = 0.5, 1.0
    f = tmp_path / "s.json"
    f.write_text(json.dumps(d))
    out = tmp_path / "r.json"
    code = run(["plan", str(f), "--start-heading", "-1.25", "--goal-heading", str(3 * math.pi), "--out", str(out)])
    assert code in (0, 1) and capsys.readouterr().err == ""
    assert seen[-1].start_heading == -1.25 and seen[-1].goal_heading == math.pi  # normalised like the file's
    # the file's headings when no flag is given, 'free' clears one
    assert run(["plan", str(f), "--goal-heading", "free"]) in (0, 1)
    assert seen[-1].start_heading == 0.5 and seen[-1].goal_heading is None
    # the result carries poses, one per path point
    res = json.loads(out.read_text())
    assert len(res["poses"]) == len(res["path"]) and all(len(p) == 3 for p in res["poses"])
    assert [p[:2] for p in res["poses"]] == res["path"]


def test_plan_heading_flag_is_checked_before_loading(capsys, monkeypatch, tmp_path):
    monkeypatch.chdir(tmp_path)
    # both the scenario and the heading are bad: the heading, a flag, is reported before any loading
    assert run(["plan", "no-such-scenario", "--method", "pso", "--start-heading", "nan"]) == 2
    assert "start_heading" in capsys.readouterr().err


def _heading_builtin(monkeypatch):
    import hybridplan.datasets.builtin as builtins

    d = load_builtin("yarpiz").to_dict()
    d["name"], d["start_heading"], d["goal_heading"] = "headed", 0.75, -2.0
    text = json.dumps(d, indent=2) + "\n"
    monkeypatch.setattr(builtins, "builtin_names", lambda: ("headed",))
    monkeypatch.setattr(builtins, "builtin_json", lambda name: text)
    monkeypatch.setattr(builtins, "load_builtin", lambda name: Scenario.from_dict(json.loads(text)))


def test_scenarios_show_and_list_print_headings(capsys, monkeypatch):
    _heading_builtin(monkeypatch)
    assert run(["scenarios", "--show", "headed"]) == 0
    shown = json.loads(capsys.readouterr().out)
    assert shown["start_heading"] == 0.75 and shown["goal_heading"] == -2.0
    s = Scenario.from_dict(shown)
    assert (s.start_heading, s.goal_heading) == (0.75, -2.0)
    assert run(["scenarios"]) == 0
    line = capsys.readouterr().out.strip()
    assert "start_heading 0.75" in line and "goal_heading -2" in line


def test_scenarios_list_omits_free_headings(capsys):
    assert run(["scenarios"]) == 0
    lines = capsys.readouterr().out.strip().splitlines()
    for name, line in zip(builtin_names(), lines):
        s = load_builtin(name)
        assert ("start_heading" in line) == (s.start_heading is not None)
        assert ("goal_heading" in line) == (s.goal_heading is not None)


# --------------------------------------------------------------------------------------------
# start-up: the command loads only what the command uses


@pytest.mark.slow  # a child interpreter that plans
def test_plan_without_plot_loads_no_plotting_or_heavy_stack(tmp_path):
    import os
    import subprocess
    import sys

    code = ("import sys\nfrom hybridplan.cli import main\n"
            f"code = main(['plan', 'seed-env1', '--method', 'pso', '--seed', '0', '--out', {str(tmp_path / 'r.json')!r}])\n"
            "heavy = sorted({m.split('.')[0] for m in sys.modules} & {'matplotlib', 'ompl', 'dask', 'distributed', 'casadi'})\n"
            "mine = sorted(m for m in ('hybridplan.plotting', 'hybridplan.bench.runner', 'hybridplan.bench.report',\n"
            "                          'hybridplan.methods.ompl') if m in sys.modules)\n"
            "print('LOADED', heavy + mine)\nsys.exit(code)")
    env = dict(os.environ, PYTHONPATH=os.pathsep.join(p for p in sys.path if p))
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120, env=env)
    assert proc.returncode in (0, 1), proc.stderr
    assert "LOADED []" in proc.stdout, proc.stdout
