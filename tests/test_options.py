"""The one options mechanism (:mod:`hybridplan.options`): checks, dotted field paths, coercion, show_options."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

import hybridplan as hp
from hybridplan.errors import OptionsError
from hybridplan.methods.graph import GraphOptions
from hybridplan.methods.hybrid_options import HybridOptions, RefineMethodOptions
from hybridplan.methods.ompl.options import OMPLOptions
from hybridplan.methods.registry import METHODS, method_names, options_type, show_options
from hybridplan.methods.swarm import DMSPSOOptions, SeedPlannerOptions
from hybridplan.options import (CHECK, Bool, Int, OneOf, Points, Real, coerce, describe, nested, option,
                                options_dataclass)
from hybridplan.search.corridor_refine import CorridorOptions
from hybridplan.search.pso import PSOOptions
from hybridplan.search.refine import RefineOptions


def _error(call) -> OptionsError:
    with pytest.raises(OptionsError) as info:
        call()
    assert isinstance(info.value, ValueError)
    return info.value


def _plan(method, options):
    # every case below fails in the options, before any planning work
    return _error(lambda: hp.plan("seed-env1", method=method, options=options, seed=0, optimality_gap=False))


# -- dotted paths through plan() ---------------------------------------------------------------------
@pytest.mark.parametrize("method, options, field", [
    # hybrid's sub-options: pso (the seed planner, whose own pso is the swarm), refine, corridor
    ("hybrid", {"pso": {"pso": {"n_particles": -1}}}, "hybrid.pso.pso.n_particles"),
    ("hybrid", {"pso": {"n_free": -1}}, "hybrid.pso.n_free"),
    ("hybrid", {"pso": "fast"}, "hybrid.pso"),
    ("hybrid", {"refine": {"k_nearest": 0}}, "hybrid.refine.k_nearest"),
    ("hybrid", {"refine": {"n_ctrl": 5, "degree": 5}}, "hybrid.refine.n_ctrl"),  # a rule across fields
    ("hybrid", {"corridor": {"reach": 0.0}}, "hybrid.corridor.reach"),
    ("hybrid", {"corridor": {"qp_solver": "daqp"}}, "hybrid.corridor.objective"),  # a rule across fields
    ("hybrid", {"multistart": 65}, "hybrid.multistart"),
    ("pso", {"pso": {"inertia_damping": 1.5}}, "pso.pso.inertia_damping"),
    ("dms-pso", {"pso": {"dms_swarm_size": 0}}, "dms-pso.pso.dms_swarm_size"),
    ("pso-bezier", {"curve": "nurbs"}, "pso-bezier.curve"),
    ("graph", {"max_angle_step": 0.0}, "graph.max_angle_step"),
    ("graph", {"margin": -1.0}, "graph.margin"),
    ("rrtstar", {"range": -1}, "rrtstar.range"),
    ("bitstar-dubins", {"goal_headings": 0}, "bitstar-dubins.goal_headings"),
    ("refine", {"initial_control_points": [[0, 0], [1, 1], [2, 2]]}, "refine.initial_control_points"),
    ("graph+refine", {"refine": {"tol": 0.0}}, "graph+refine.refine.tol"),
])
def test_plan_names_the_full_dotted_path(method, options, field):
    assert _plan(method, options).field == field


def test_unknown_key_names_its_path_and_suggests_the_closest_name():
    e = _plan("hybrid", {"pso": {"n_particlez": 5}})
    assert e.field == "hybrid.pso.n_particlez"
    # the swarm's settings are one level down (hybrid.pso.pso): the suggestion says where
    assert "did you mean 'pso.n_particles'" in str(e)
    e = _plan("hybrid", {"pso": {"n_particles": -1}})
    assert e.field == "hybrid.pso.n_particles" and "'pso.n_particles'" in str(e)
    e = _plan("dms-pso", {"pso": {"varient": "gbest"}})
    assert e.field == "dms-pso.pso.varient" and "did you mean 'variant'" in str(e)
    e = _plan("hybrid", {"corridr": {}})
    assert e.field == "hybrid.corridr" and "did you mean 'corridor'" in str(e)
    e = _plan("graph", {"zzz": 1})
    assert e.field == "graph.zzz" and "did you mean" not in str(e)  # nothing close


def test_direct_construction_names_the_bare_field():
    assert _error(lambda: PSOOptions(n_particles=-1)).field == "n_particles"
    assert _error(lambda: RefineOptions(degree=6)).field == "degree"
    assert _error(lambda: CorridorOptions(rows_per_point=0)).field == "rows_per_point"
    assert _error(lambda: OMPLOptions(goal_bias=2.0)).field == "goal_bias"
    # a mapping given to a nested field is coerced with the parent's prefix
    assert _error(lambda: SeedPlannerOptions(pso={"max_iter": 0})).field == "pso.max_iter"
    assert _error(lambda: HybridOptions(pso={"pso": {"max_iter": 0}})).field == "pso.pso.max_iter"
    # ... and an instance built first names its field when it is built
    assert _error(lambda: HybridOptions(pso=SeedPlannerOptions(pso=PSOOptions(max_iter=0)))).field == "max_iter"


@pytest.mark.parametrize("typ, kw", [
    (PSOOptions, {"n_particles": 0}), (PSOOptions, {"variant": "ring"}), (SeedPlannerOptions, {"n_samples": 1}),
    (RefineOptions, {"n_ctrl": 4, "degree": 4}), (CorridorOptions, {"tol": -1.0}), (GraphOptions, {"margin": -1.0}),
    (OMPLOptions, {"simplify": 1}), (HybridOptions, {"fallback": "oracle"}),
])
def test_same_error_from_a_dict_or_an_instance(typ, kw):
    direct = _error(lambda: typ(**kw))
    via_dict = _error(lambda: coerce(typ, kw))
    via_replace = _error(lambda: dataclasses.replace(typ(), **kw))
    for e in (via_dict, via_replace):
        assert (e.field, e.expected, e.got, str(e)) == (direct.field, direct.expected, direct.got, str(direct))
    nested_err = _error(lambda: coerce(typ, kw, "m"))
    assert nested_err.field == f"m.{direct.field}" and nested_err.expected == direct.expected


@pytest.mark.parametrize("typ, name", [
    (PSOOptions, "n_particles"), (PSOOptions, "max_iter"), (PSOOptions, "stall_iterations"),
    (SeedPlannerOptions, "n_free"), (RefineOptions, "n_ctrl"), (RefineOptions, "print_level"),
    (CorridorOptions, "max_iterations"), (HybridOptions, "multistart"), (OMPLOptions, "interpolate"),
    (OMPLOptions, "goal_headings"), (RefineMethodOptions, "degree"),
])
@pytest.mark.parametrize("bad", [True, False, np.bool_(True), 2.0, "3"])
def test_ints_reject_bools_floats_and_strings(typ, name, bad):
    assert _error(lambda: typ(**{name: bad})).field == name
    typ(**{name: np.int64(8)})  # numpy integers are integers


@pytest.mark.parametrize("typ, name", [
    (PSOOptions, "inertia"), (SeedPlannerOptions, "beta"), (GraphOptions, "max_angle_step"),
    (CorridorOptions, "smoothing"), (OMPLOptions, "time_limit"), (RefineOptions, "start_heading"),
])
@pytest.mark.parametrize("bad", [True, float("nan"), float("inf"), "0.1", [0.1]])
def test_numbers_reject_bools_and_non_finite(typ, name, bad):
    assert _error(lambda: typ(**{name: bad})).field == name


def test_bool_option_rejects_ints():
    assert _error(lambda: OMPLOptions(simplify=1)).field == "simplify"
    assert OMPLOptions(simplify=np.bool_(True)).simplify


def test_valid_inputs_still_accepted():
    # numpy scalars, optional Nones, bounds that are closed
    PSOOptions(n_particles=np.int32(5), inertia=np.float32(0.5), inertia_damping=1.0, target_cost=-1,
               stall_iterations=None, dms_global_fraction=0.0)
    RefineOptions(n_ctrl=4, degree=3, start_heading=np.pi, margin=0)
    assert RefineMethodOptions(initial_control_points=np.array([[0, 0], [1, 2]])).initial_control_points == (
        (0.0, 0.0), (1.0, 2.0))
    assert HybridOptions(pso={"pso": {"n_particles": 7}}).pso.pso.n_particles == 7
    assert HybridOptions(route_tolerance=None, multistart=64).multistart == 64
    assert CorridorOptions(qp_solver="daqp", objective="energy").qp_solver == "daqp"
    assert DMSPSOOptions().pso.variant == "dms"
    opts = HybridOptions()
    assert coerce(HybridOptions, opts) is opts and coerce(HybridOptions, None) == opts


def test_wrong_type_of_options():
    # the options argument of plan() itself; a nested value of the wrong type is named by its path
    e = _plan("pso", [1, 2])
    assert e.field == "options" and "SeedPlannerOptions" in str(e)
    assert _error(lambda: hp.plan("seed-env1", "pso", options=GraphOptions())).field == "options"
    assert _plan("hybrid", {"refine": 3}).field == "hybrid.refine"
    assert _error(lambda: coerce(PSOOptions, 3)).field == "options"
    assert _error(lambda: coerce(PSOOptions, 3, "a.b")).field == "a.b"


# -- every registered method -----------------------------------------------------------------------
@pytest.mark.parametrize("name", sorted(METHODS))
def test_every_options_type_constructs_and_every_field_is_shown(name):
    typ = options_type(name)
    default = typ()
    assert coerce(typ, {}) == default == coerce(typ, dataclasses.asdict(default))
    text = show_options(name)
    assert text.startswith(f"{name}: ")
    rows = describe(typ)
    shown = {line.split(" : ")[0].strip() for line in text.splitlines() if " : " in line}
    assert {r.name for r in rows} <= shown
    for f in dataclasses.fields(typ):
        assert f.name in shown and CHECK in f.metadata
    for r in rows:
        assert r.description, f"{name}: {r.name} has no description"
        assert r.type


def test_show_options_of_every_method_and_disp(capsys):
    everything = show_options()
    for name in method_names():
        assert f"\n{name}: " in "\n" + everything
    assert capsys.readouterr().out == ""
    text = show_options("graph", disp=True)
    assert capsys.readouterr().out.strip() == text.strip()
    assert "max_angle_step : float, default 0.02" in text
    with pytest.raises(hp.UnknownMethodError):
        show_options("no-such-method")


def test_show_options_expands_nested_with_their_own_defaults():
    text = show_options("dms-pso")
    assert "pso.variant : {\"gbest\", \"dms\"}, default 'dms'" in text
    text = show_options("hybrid")
    for path in ("pso.pso.n_particles", "refine.n_ctrl", "corridor.qp_solver"):
        assert f" {path} : " in text


# -- the mechanism itself --------------------------------------------------------------------------
def test_checks_describe_what_they_expect():
    assert Int(1).expected == "an integer >= 1"
    assert Int(1, 32).expected == "an integer in [1, 32]"
    assert Real(0.0, 1.0, open_low=True).expected == "a number in (0, 1]"
    assert Real(0.0, optional=True).expected == "None or a number >= 0"
    assert Real().expected == "a finite number"
    assert OneOf(("a", "b")).expected == "one of ['a', 'b']"
    assert Bool().expected == "a bool"
    assert Points().expected == "a sequence of (x, y) points"
    e = _error(lambda: Real(0.0, 1.0, open_high=True)(1.0, "x"))
    assert (e.field, e.got) == ("x", 1.0)
    assert _error(lambda: OneOf((1, 2))(True, "k")).field == "k"  # True == 1, but a bool is no choice
    assert _error(lambda: OneOf(("a",))(np.array(["a", "a"]), "k")).field == "k"


def test_a_field_without_a_check_is_refused_at_definition():
    with pytest.raises(TypeError):
        @options_dataclass
        class Bad:
            x: int = 1

    with pytest.raises(TypeError):
        @options_dataclass
        class AlsoBad:
            x: int = option(1, Int(0))

            def __post_init__(self):
                pass

    @options_dataclass
    class Good:
        """Attributes
        ----------
        x : int, default 1
            An x.
        inner : PSOOptions
            The swarm.
        """

        x: int = option(1, Int(0))
        inner: PSOOptions = nested(PSOOptions)

    assert _error(lambda: coerce(Good, {"inner": {"c1": -1}}, "g")).field == "g.inner.c1"
    rows = describe(Good)
    assert rows[0] == ("x", "int", 1, "An x.", 0)
    assert rows[1].name == "inner" and rows[2].name == "inner.n_particles" and rows[2].depth == 1


def test_nested_mapping_keeps_the_fields_own_default():
    """A dict for a nested field overrides that field's default, not the type's: DMS-PSO's swarm
    given only a particle count stays a DMS swarm."""
    opts = coerce(DMSPSOOptions, {"pso": {"n_particles": 10}})
    assert opts.pso.variant == "dms" and opts.pso.n_particles == 10
    assert coerce(DMSPSOOptions, {"pso": {"variant": "gbest"}}).pso.variant == "gbest"
    with pytest.raises(OptionsError, match=r"pso\.n_particle\b.*did you mean 'n_particles'"):
        coerce(DMSPSOOptions, {"pso": {"n_particle": 10}})
