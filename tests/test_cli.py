"""The command line through ``hybridplan.cli.main`` (always with ``--method pso``)."""

import json

import numpy as np
import pytest
from scipy.interpolate import BSpline

from hybridplan.builtins import builtin_names, load_builtin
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
