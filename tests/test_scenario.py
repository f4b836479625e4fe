"""Scenario validation (every rule of formats.md) and JSON round trips."""

import copy
import json
import math

import numpy as np
import pytest

import hybridplan as hp
from hybridplan.datasets.builtin import builtin_json, builtin_names, load_builtin
from hybridplan.errors import HybridPlanError, ScenarioError
from hybridplan.io.json_files import as_scenario, load_scenario, save_scenario
from hybridplan.io import scenario_from_dict
from hybridplan.scenario import Scenario
from hybridplan.world import Circle, Polygon, World


def base():
    """A valid scenario dict with a circle and a polygon."""
    return {
        "name": "t",
        "bounds": [0.0, 0.0, 10.0, 10.0],
        "start": [1.0, 1.0],
        "goal": [9.0, 9.0],
        "obstacles": [
            {"type": "circle", "center": [5.0, 5.0], "radius": 1.0},
            {"type": "polygon", "vertices": [[2.0, 6.0], [3.0, 6.0], [3.0, 7.0], [2.0, 7.0]]},
        ],
        "clearance": 0.1,
        "max_curvature": None,
    }


def test_base_is_valid():
    s = Scenario.from_dict(base())
    assert s.name == "t"
    assert s.world.bounds == (0.0, 0.0, 10.0, 10.0)
    assert s.start == (1.0, 1.0) and s.goal == (9.0, 9.0)
    assert s.world.obstacles[0] == Circle((5.0, 5.0), 1.0)
    assert isinstance(s.world.obstacles[1], Polygon)
    assert s.clearance == 0.1 and s.max_curvature is None


def test_scenario_error_is_value_error():
    assert issubclass(ScenarioError, ValueError)
    assert issubclass(ScenarioError, HybridPlanError)


# --------------------------------------------------------------------------------------------
# round trips


@pytest.mark.parametrize("name", builtin_names())
def test_builtin_roundtrip_dict(name):
    s = load_builtin(name)
    d = s.to_dict()
    assert Scenario.from_dict(d) == s
    # the dict is plain JSON
    assert Scenario.from_dict(json.loads(json.dumps(d, allow_nan=False))) == s
    # and it matches the shipped file on every formats.md key
    raw = json.loads(builtin_json(name))
    for key in ("name", "bounds", "start", "goal", "obstacles"):
        assert d[key] == raw[key]


@pytest.mark.parametrize("name", builtin_names())
def test_builtin_roundtrip_file(name, tmp_path):
    s = load_builtin(name)
    f = tmp_path / f"{name}.json"
    save_scenario(s, f)
    t = load_scenario(f)
    assert t == s
    assert as_scenario(str(f)) == s
    assert as_scenario(name) == s


def test_builtins_exist():
    names = builtin_names()
    assert {"seed-env1", "seed-env2", "seed-env3", "yarpiz"} <= set(names)


def test_roundtrip_with_polygon_clearance_curvature(tmp_path):
    d = base()
    d["max_curvature"] = 2.5
    s = Scenario.from_dict(d)
    assert Scenario.from_dict(s.to_dict()) == s
    f = tmp_path / "s.json"
    save_scenario(s, f)
    t = load_scenario(f)
    assert t == s and t.max_curvature == 2.5 and t.clearance == 0.1


def test_extra_keys_are_accepted():
    d = base()
    d["description"] = "anything"
    d["author"] = {"nested": [1, 2]}
    d["obstacles"][0]["color"] = "red"
    d["obstacles"][1]["label"] = "box"
    s = Scenario.from_dict(d)
    assert s == Scenario.from_dict(base())


def test_optional_keys_default():
    d = base()
    del d["clearance"], d["max_curvature"]
    s = Scenario.from_dict(d)
    assert s.clearance == 0.0 and s.max_curvature is None


def test_empty_obstacles_allowed():
    d = base()
    d["obstacles"] = []
    s = Scenario.from_dict(d)
    assert s.world.obstacles == ()


# --------------------------------------------------------------------------------------------
# every rule: ScenarioError naming the key


def _set(path, value):
    def f(d):
        target = d
        for k in path[:-1]:
            target = target[k]
        target[path[-1]] = value
        return d

    return f


def _del(key):
    def f(d):
        del d[key]
        return d

    return f


NAN, INF = float("nan"), float("inf")

CASES = [
    # missing required keys
    ("missing name", _del("name"), "name"),
    ("missing bounds", _del("bounds"), "bounds"),
    ("missing start", _del("start"), "start"),
    ("missing goal", _del("goal"), "goal"),
    ("missing obstacles", _del("obstacles"), "obstacles"),
    ("circle missing radius", _set(["obstacles", 0], {"type": "circle", "center": [5.0, 5.0]}), "obstacles[0].radius"),
    ("circle missing center", _set(["obstacles", 0], {"type": "circle", "radius": 1.0}), "obstacles[0].center"),
    ("polygon missing vertices", _set(["obstacles", 1], {"type": "polygon"}), "obstacles[1].vertices"),
    # NaN / infinite numbers
    ("nan start", _set(["start", 0], NAN), "start"),
    ("inf goal", _set(["goal", 1], INF), "goal"),
    ("nan bounds", _set(["bounds", 2], NAN), "bounds"),
    ("inf bounds", _set(["bounds", 0], -INF), "bounds"),
    ("nan center", _set(["obstacles", 0, "center", 0], NAN), "obstacles[0].center"),
    ("inf center", _set(["obstacles", 0, "center", 1], INF), "obstacles[0].center"),
    ("nan radius", _set(["obstacles", 0, "radius"], NAN), "obstacles[0].radius"),
    ("inf radius", _set(["obstacles", 0, "radius"], INF), "obstacles[0].radius"),
    ("nan vertex", _set(["obstacles", 1, "vertices", 2, 0], NAN), "obstacles[1].vertices"),
    ("nan clearance", _set(["clearance"], NAN), "clearance"),
    ("inf clearance", _set(["clearance"], INF), "clearance"),
    ("nan max_curvature", _set(["max_curvature"], NAN), "max_curvature"),
    # non-positive radius
    ("zero radius", _set(["obstacles", 0, "radius"], 0.0), "obstacles[0].radius"),
    ("negative radius", _set(["obstacles", 0, "radius"], -1.0), "obstacles[0].radius"),
    # other non-positive / negative numbers
    ("negative clearance", _set(["clearance"], -0.1), "clearance"),
    ("zero max_curvature", _set(["max_curvature"], 0.0), "max_curvature"),
    # degenerate polygons
    ("collinear polygon", _set(["obstacles", 1, "vertices"], [[2.0, 6.0], [3.0, 7.0], [4.0, 8.0]]), "obstacles[1].vertices"),
    ("collinear 4-gon", _set(["obstacles", 1, "vertices"], [[2.0, 6.0], [3.0, 6.0], [4.0, 6.0], [5.0, 6.0]]), "obstacles[1].vertices"),
    ("two vertices", _set(["obstacles", 1, "vertices"], [[2.0, 6.0], [3.0, 6.0]]), "obstacles[1].vertices"),
    ("no vertices", _set(["obstacles", 1, "vertices"], []), "obstacles[1].vertices"),
    (
        "closed ring",
        _set(["obstacles", 1, "vertices"], [[2.0, 6.0], [3.0, 6.0], [3.0, 7.0], [2.0, 7.0], [2.0, 6.0]]),
        "obstacles[1].vertices",
    ),
    ("bow-tie", _set(["obstacles", 1, "vertices"], [[2.0, 6.0], [3.0, 7.0], [3.0, 6.0], [2.0, 7.0]]), "obstacles[1].vertices"),
    ("repeated vertex", _set(["obstacles", 1, "vertices"], [[2.0, 6.0], [3.0, 6.0], [2.0, 6.0], [2.0, 7.0]]), "obstacles[1].vertices"),
    # inverted / empty bounds
    ("inverted x bounds", _set(["bounds"], [10.0, 0.0, 0.0, 10.0]), "bounds"),
    ("inverted y bounds", _set(["bounds"], [0.0, 10.0, 10.0, 0.0]), "bounds"),
    ("empty x bounds", _set(["bounds"], [0.0, 0.0, 0.0, 10.0]), "bounds"),
    ("three bounds", _set(["bounds"], [0.0, 0.0, 10.0]), "bounds"),
    # start / goal outside the bounds
    ("start outside", _set(["start"], [-1.0, 1.0]), "start"),
    ("goal outside", _set(["goal"], [9.0, 10.5]), "goal"),
    # start / goal too close to an obstacle (clearance 0.1)
    ("start near circle", _set(["start"], [6.05, 5.0]), "start"),
    ("start inside circle", _set(["start"], [5.0, 5.0]), "start"),
    ("goal near polygon", _set(["goal"], [3.05, 6.5]), "goal"),
    ("goal inside polygon", _set(["goal"], [2.5, 6.5]), "goal"),
    # start == goal
    ("start equals goal", _set(["goal"], [1.0, 1.0]), "goal"),
    # unknown obstacle type
    ("unknown type", _set(["obstacles", 0, "type"], "rectangle"), "obstacles[0].type"),
    ("no type", _set(["obstacles", 0], {"center": [5.0, 5.0], "radius": 1.0}), "obstacles[0]"),
    # wrong types
    ("string coordinate", _set(["start", 0], "1.0"), "start"),
    ("bool coordinate", _set(["goal", 0], True), "goal"),
    ("string radius", _set(["obstacles", 0, "radius"], "1.0"), "obstacles[0].radius"),
    ("bool radius", _set(["obstacles", 0, "radius"], True), "obstacles[0].radius"),
    ("string clearance", _set(["clearance"], "0.1"), "clearance"),
    ("bool clearance", _set(["clearance"], False), "clearance"),
    ("string bounds", _set(["bounds"], "0 0 10 10"), "bounds"),
    ("string bound", _set(["bounds", 3], "10"), "bounds"),
    ("bool bound", _set(["bounds", 3], True), "bounds"),
    ("point of 3", _set(["start"], [1.0, 1.0, 1.0]), "start"),
    ("string point", _set(["start"], "11"), "start"),
    ("obstacles not a list", _set(["obstacles"], {"type": "circle"}), "obstacles"),
    ("obstacle not an object", _set(["obstacles", 0], [5.0, 5.0, 1.0]), "obstacles[0]"),
    ("numeric name", _set(["name"], 5), "name"),
    ("empty name", _set(["name"], ""), "name"),
    ("string max_curvature", _set(["max_curvature"], "1"), "max_curvature"),
    ("string vertex", _set(["obstacles", 1, "vertices", 0], "2,6"), "obstacles[1].vertices"),
    ("null start", _set(["start"], None), "start"),
    ("object start", _set(["start"], {"x": 1.0, "y": 1.0}), "start"),
    ("object center", _set(["obstacles", 0, "center"], {"x": 5.0, "y": 5.0}), "obstacles[0].center"),
    ("object vertex", _set(["obstacles", 1, "vertices", 0], {"x": 2.0, "y": 6.0}), "obstacles[1].vertices"),
    ("object bounds", _set(["bounds"], {"xmin": 0.0, "ymin": 0.0, "xmax": 10.0, "ymax": 10.0}), "bounds"),
]


@pytest.mark.parametrize("label,mutate,key", CASES, ids=[c[0] for c in CASES])
def test_invalid_scenario_dict(label, mutate, key):
    d = mutate(copy.deepcopy(base()))
    with pytest.raises(ScenarioError) as info:
        Scenario.from_dict(d)
    assert isinstance(info.value, ValueError)
    assert key in str(info.value), f"{label}: message {str(info.value)!r} does not name {key!r}"
    assert info.value.field.startswith(key.split("[")[0])


@pytest.mark.parametrize("label,mutate,key", CASES, ids=[c[0] for c in CASES])
def test_invalid_scenario_through_plan_raises_before_work(label, mutate, key):
    d = mutate(copy.deepcopy(base()))
    with pytest.raises(ScenarioError) as info:
        hp.plan(d, method="pso", seed=0, optimality_gap=False)
    assert key in str(info.value)


def test_not_a_mapping():
    with pytest.raises(ScenarioError) as info:
        Scenario.from_dict([1, 2, 3])
    assert "scenario" in str(info.value)


def test_constructor_validates_too():
    world = World((0.0, 0.0, 10.0, 10.0), (Circle((5.0, 5.0), 1.0),))
    with pytest.raises(ScenarioError, match="start"):
        Scenario("x", world, (11.0, 1.0), (9.0, 9.0))
    with pytest.raises(ScenarioError, match="goal"):
        Scenario("x", world, (1.0, 1.0), (5.5, 5.0))
    with pytest.raises(ScenarioError, match="clearance"):
        Scenario("x", world, (1.0, 1.0), (9.0, 9.0), clearance=math.nan)
    s = Scenario("x", world, (1.0, 1.0), (9.0, 9.0))
    with pytest.raises(ScenarioError, match="start"):
        s.replace(start=(5.2, 5.2))
    # a point exactly at the clearance distance is allowed
    ok = Scenario("x", world, (7.0, 5.0), (9.0, 9.0), clearance=1.0)
    assert ok.start == (7.0, 5.0)


def test_numpy_numbers_accepted():
    d = base()
    d["start"] = np.array([1.0, 1.0])
    d["obstacles"][0]["radius"] = np.float32(1.0)
    d["clearance"] = np.int64(0)
    s = Scenario.from_dict(d)
    assert s.start == (1.0, 1.0) and s.clearance == 0.0


# --------------------------------------------------------------------------------------------
# JSON text through load_scenario


JSON_CONSTANT_CASES = [
    ('"clearance": 0.1', '"clearance": NaN', "clearance"),
    ('"radius": 1.0', '"radius": Infinity', "obstacles[0].radius"),
    ('"start": [1.0, 1.0]', '"start": [-Infinity, 1.0]', "start"),
]


@pytest.mark.parametrize("old,new,key", JSON_CONSTANT_CASES, ids=[c[2] for c in JSON_CONSTANT_CASES])
def test_load_scenario_rejects_nan_json_and_names_key(tmp_path, old, new, key):
    text = json.dumps(base())
    assert old in text
    f = tmp_path / "bad.json"
    f.write_text(text.replace(old, new, 1))
    with pytest.raises(ScenarioError) as info:
        load_scenario(f)
    assert "NaN" in str(info.value) or "Infinity" in str(info.value) or "finite" in str(info.value)
    assert key in str(info.value), f"message {str(info.value)!r} does not name the key {key!r}"


def test_load_scenario_invalid_json_and_missing_file(tmp_path):
    f = tmp_path / "bad.json"
    f.write_text('{"name": "x",')
    with pytest.raises(ScenarioError, match="JSON"):
        load_scenario(f)
    with pytest.raises(ScenarioError, match="scenario"):
        load_scenario(tmp_path / "nope.json")


@pytest.mark.parametrize("label,mutate,key", CASES[:12], ids=[c[0] for c in CASES[:12]])
def test_load_scenario_file_rules(tmp_path, label, mutate, key):
    d = mutate(copy.deepcopy(base()))
    f = tmp_path / "s.json"
    # Python's json writes NaN/Infinity as bare constants, which the loader must refuse too
    f.write_text(json.dumps(d))
    with pytest.raises(ScenarioError):
        load_scenario(f)


def test_as_scenario_unknown_name():
    with pytest.raises(ScenarioError) as info:
        as_scenario("no-such-scenario")
    assert "no-such-scenario" in str(info.value)
    assert "yarpiz" in str(info.value)  # the built-ins are listed


# --------------------------------------------------------------------------------------------
# start_heading / goal_heading (formats.md: finite radians, CCW from +x; null or absent = free)

HEADING_KEYS = ("start_heading", "goal_heading")
BAD_HEADINGS = [
    ("nan", NAN), ("inf", INF), ("-inf", -INF), ("true", True), ("false", False), ("string", "1.0"),
    ("empty string", ""), ("list", [1.0]), ("object", {"rad": 1.0}), ("numpy nan", np.float64("nan")),
    ("numpy bool", np.bool_(True)),
]


@pytest.mark.parametrize("key", HEADING_KEYS)
@pytest.mark.parametrize("label,value", BAD_HEADINGS, ids=[b[0] for b in BAD_HEADINGS])
def test_bad_heading_names_the_key(key, label, value):
    d = base()
    d[key] = value
    with pytest.raises(ScenarioError) as info:
        Scenario.from_dict(d)
    assert info.value.field == key and key in str(info.value)
    # the constructor and replace() validate the same way
    s = Scenario.from_dict(base())
    with pytest.raises(ScenarioError) as info:
        s.replace(**{key: value})
    assert info.value.field == key
    with pytest.raises(ScenarioError) as info:
        Scenario("x", s.world, s.start, s.goal, **{key: value})
    assert info.value.field == key
    # and through plan(), before any work
    with pytest.raises(ScenarioError, match=key):
        hp.plan(d, method="pso", seed=0, optimality_gap=False)


@pytest.mark.parametrize("key", HEADING_KEYS)
def test_bad_heading_rejected_before_loading_maps(key, tmp_path):
    # the map does not exist: a bad heading is reported first (nothing is loaded for it)
    d = base()
    d["obstacles"] = [{"type": "occupancy_grid", "map": "missing.yaml"}]
    d[key] = "north"
    with pytest.raises(ScenarioError) as info:
        scenario_from_dict(d, base_dir=tmp_path)
    assert info.value.field == key


GOOD_HEADINGS = [0.0, 1.0, -1.0, 0.5 * math.pi, -0.5 * math.pi, math.pi, -math.pi, 3 * math.pi, -3 * math.pi,
                 2 * math.pi, 7.5, -100.25, 1e3, 3, np.float64(0.3), np.float32(-2.5), np.int64(-4)]


@pytest.mark.parametrize("value", GOOD_HEADINGS, ids=[repr(v) for v in GOOD_HEADINGS])
@pytest.mark.parametrize("key", HEADING_KEYS)
def test_valid_heading_normalised_and_round_trips(key, value, tmp_path):
    d = base()
    d[key] = value
    s = Scenario.from_dict(d)
    h = getattr(s, key)
    assert type(h) is float
    assert -math.pi < h <= math.pi
    # the same direction
    assert abs(math.cos(h) - math.cos(float(value))) <= 1e-12 and abs(math.sin(h) - math.sin(float(value))) <= 1e-12
    other = "goal_heading" if key == "start_heading" else "start_heading"
    assert getattr(s, other) is None
    # round trips: dict, JSON text, file
    out = s.to_dict()
    assert out[key] == h and out[other] is None
    again = Scenario.from_dict(json.loads(json.dumps(out, allow_nan=False)))
    assert abs(getattr(again, key) - h) <= 1e-15 and again == s
    f = tmp_path / "s.json"
    save_scenario(s, f)
    loaded = load_scenario(f)
    assert abs(getattr(loaded, key) - h) <= 1e-15 and loaded == s


def test_heading_normalisation_to_half_open_interval():
    world = World((0.0, 0.0, 10.0, 10.0), ())
    s = Scenario("x", world, (1.0, 1.0), (9.0, 9.0), start_heading=3 * math.pi, goal_heading=-math.pi)
    assert s.start_heading == math.pi and s.goal_heading == math.pi  # (-pi, pi]: -pi is pi
    assert Scenario("x", world, (1.0, 1.0), (9.0, 9.0), start_heading=2 * math.pi).start_heading == 0.0
    assert Scenario("x", world, (1.0, 1.0), (9.0, 9.0), start_heading=-0.5 * math.pi).start_heading == -0.5 * math.pi
    # normalising twice changes nothing
    assert s.replace(start_heading=s.start_heading) == s


def test_headings_free_by_default_null_or_absent():
    d = base()
    s = Scenario.from_dict(d)
    assert s.start_heading is None and s.goal_heading is None
    out = s.to_dict()
    assert out["start_heading"] is None and out["goal_heading"] is None  # written like max_curvature
    d["start_heading"], d["goal_heading"] = None, None
    assert Scenario.from_dict(d) == s


def test_headings_compared_and_replace():
    s = Scenario.from_dict(base())
    t = s.replace(start_heading=0.25, goal_heading=-1.0)
    assert (t.start_heading, t.goal_heading) == (0.25, -1.0)
    assert t != s and t == s.replace(start_heading=0.25 + 2 * math.pi, goal_heading=-1.0)
    assert t.replace(start_heading=None, goal_heading=None) == s
    # positional construction of the existing fields still works
    u = Scenario("t", s.world, s.start, s.goal, 0.1, None)
    assert u.start_heading is None and u == s


def test_from_dict_reads_no_files():
    # Scenario is pure data: a grid named by its map file is read by the io layer, not here
    d = base()
    d["obstacles"] = [d["obstacles"][0], {"type": "occupancy_grid", "map": "office.yaml"}]
    with pytest.raises(ScenarioError) as info:
        Scenario.from_dict(d)
    assert info.value.field == "obstacles[1]" and "scenario_from_dict" in str(info.value)
