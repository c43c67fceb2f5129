"""A scenario is resolved once: the model from its tagged union (the former keys still
read), the true and the controller's parameters, the names, limits and flat output, in a
frozen copy that the builders pass down."""

import ast
import copy
import dataclasses
from pathlib import Path

import numpy as np
import pytest

import drake_aerial
from drake_aerial.model.spec import CustomModel, ShippedModel, resolve_model
from drake_aerial.model.model_file import ModelFile
from drake_aerial.model.parameters import SHIPPED_MODELS, three_joint_parameters
from drake_aerial.scenario import load_scenario, resolve
from drake_aerial.simulation.diagram import build_diagram
from drake_aerial.validation import BadInputError

PACKAGE = Path(drake_aerial.__file__).resolve().parent
URDF = ("{file: package://drake_aerial/paper_arm.urdf, base_body: base, "
        "end_effector_frame: end_effector}")


def _same(a, b) -> None:
    assert a.model.description == b.model.description
    assert a.names == b.names and a.joint_limits == b.joint_limits
    assert a.model.url == b.model.url
    assert dataclasses.asdict(a.parameters) == dataclasses.asdict(b.parameters)
    assert dataclasses.asdict(a.controller_parameters) == \
        dataclasses.asdict(b.controller_parameters)


@pytest.mark.parametrize("former, tagged", [
    ("three_joint", "{model: !ShippedModel {name: three_joint}}"),
    ("{model_file: " + URDF + "}", "{model: !ModelFile " + URDF + "}"),
])
def test_tagged_models_resolve_as_the_former_keys(former, tagged):
    """(three_joint: the shipped scenario of that name, with its gains, against it with
    its model given as a tagged !ShippedModel.)"""
    if former == "three_joint":
        a = load_scenario(scenario_name=former)
        b = load_scenario(scenario_name=former, scenario_text=tagged)
        assert a.model == "three_joint" and b.model == ShippedModel(name="three_joint")
    else:
        a, b = load_scenario(scenario_text=former), load_scenario(scenario_text=tagged)
    _same(resolve(a), resolve(b))


def test_custom_model_as_tagged_union_and_former_key():
    paper = SHIPPED_MODELS["paper"]()
    fields = {f.name: getattr(paper, f.name) for f in dataclasses.fields(paper)}
    former = load_scenario(scenario_name="paper")
    former.custom_model = copy.deepcopy(paper)
    tagged = load_scenario(scenario_name="paper")
    tagged.model = CustomModel(**copy.deepcopy(fields))
    a, b = resolve(former), resolve(tagged)
    _same(a, b)
    assert type(b.parameters) is type(paper)
    assert a.model.description == "custom_model" and a.model.url is None


def test_a_shipped_name_resolves_to_its_parameters_and_url():
    model = resolve_model(ShippedModel(name="three_joint"))
    assert dataclasses.asdict(model.parameters) == dataclasses.asdict(three_joint_parameters())
    assert model.url == "package://drake_aerial/three_joint.sdf"
    assert resolve_model("three_joint").url == model.url


@pytest.mark.parametrize("text, message", [
    ("{model_file: " + URDF + ", custom_model: {}}", "give model_file or custom_model, not both"),
    ("{model: !ShippedModel {name: paper}, model_file: " + URDF + "}",
     "give model: !ShippedModel or model_file, not both"),
    ("{model: !ShippedModel {name: nope}}", "model='nope' is not a shipped model"),
    ("{model: nope}", "model='nope' is not a shipped model"),
    ("{model: !Nope {}}", "the tag '!Nope' is not one of !ShippedModel, !CustomModel, !ModelFile$"),
])
def test_bad_models_are_one_line_errors(text, message):
    with pytest.raises(BadInputError, match=message) as error:
        load_scenario(scenario_text=text)
    assert "\n" not in str(error.value)


def test_the_resolved_scenario_is_a_frozen_copy():
    scenario = load_scenario(scenario_name="paper")
    resolved = resolve(scenario)
    scenario.controller.kp = [0.0, 0.0, 0.0]
    scenario.initial_joints = [0.0, 0.0]
    assert resolved.scenario.controller.kp != scenario.controller.kp
    assert resolved.scenario.initial_joints == [-0.5, 0.5]
    with pytest.raises(dataclasses.FrozenInstanceError):
        resolved.model = None


def test_the_closed_loop_holds_what_was_resolved():
    scenario = load_scenario(scenario_name="paper", scenario_text="{duration: 0.1}")
    closed_loop = build_diagram(scenario)
    resolved = resolve(scenario)
    _same(closed_loop.resolved, resolved)
    assert closed_loop.inertia_factors == resolved.inertia_factors
    np.testing.assert_array_equal(closed_loop.resolved.initial_rotation,
                                  resolved.initial_rotation)


def _calls(path: Path, name: str) -> int:
    tree = ast.parse(path.read_text())
    return sum(1 for node in ast.walk(tree) if isinstance(node, ast.Call) and (
        getattr(node.func, "id", None) == name or getattr(node.func, "attr", None) == name))


@pytest.mark.parametrize("module, count", [
    ("simulation/diagram.py", 1), ("quadrotor/diagram.py", 1),
    ("experiments/plan_outputs.py", 1), ("experiments/optimize_outputs.py", 1)])
def test_each_builder_resolves_once(module, count):
    assert _calls(PACKAGE / module, "resolve") == count


def test_only_the_commands_resolve_a_bare_model():
    """Below the builders everything reads the resolved scenario: the model spec is
    resolved by the scenario itself, the commands' messages and a sweep's factors."""
    callers = {str(path.relative_to(PACKAGE)) for path in PACKAGE.rglob("*.py")
               if _calls(path, "model_spec") or _calls(path, "resolve_model")}
    assert callers == {"scenario.py", "cli.py", "experiments/sampling.py"}
