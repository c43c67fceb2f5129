"""One way to say off (docs/user_guide.md, "Saying off"): a part that is off is null, a
lag or a delay that is none is 0; every former spelling still reads, as the same
scenario and the same diagram; YAML dumps load back as they were; string choices are
enums that YAML writes as their values."""

import dataclasses
import json
import typing

import pytest
from pydrake.common.yaml import yaml_dump_typed, yaml_load_typed

from drake_aerial.control.force_task import ForceSource
from drake_aerial.model.environment import ContactModelName
from drake_aerial.scenario import (
    OPTIONAL_SECTIONS_ON_BY_DEFAULT, Scenario, load_scenario, scenario_yaml)
from drake_aerial.validation import BadInputError
from loop_graphs import DATA, build, graph, stored

#: (shipped scenario, a former spelling, the one spelling).
FORMER_SPELLINGS = [
    ("paper", "{disturbance: {enabled: false}}", "{disturbance: null}"),
    ("paper", "{uncertainty: {enabled: false}}", "{uncertainty: null}"),
    ("paper", "{actuators: {lag_enabled: false}}", "{actuators: {lag_time_constant: 0}}"),
    ("paper", "{actuators: {delay_enabled: false}}", "{actuators: {delay: 0}}"),
    ("paper", "{controller: {lag_compensation_lead: 0.0}}",
     "{controller: {lag_compensation_lead: null}}"),
    ("inspector", "{joint_stops: {enabled: true}}", "{joint_stops: {}}"),
    ("inspector", "{joint_stops: {enabled: false, stiffness: 300.0}}", "{}"),
    ("wall_push", "{force_task: {contact_stiffness: 0.0}}",
     "{force_task: {contact_stiffness: null}}"),
    ("wall_push", "{force_task: {force_source: observer}}",
     "{force_task: {force_source: observer}}"),
]

#: The shipped paper_nominal as it was written before "Saying off".
FORMER_PAPER_NOMINAL = """\
paper_nominal:
  controller: {ki: [0.0, 0.0, 0.0], control_period: 0.0}
  actuators: {lag_enabled: false, delay_enabled: false}
  disturbance: {enabled: false}
  uncertainty: {enabled: false}
  simulator_config: {integration_scheme: runge_kutta3, use_error_control: true,
                     max_step_size: 0.01, accuracy: 3.0e-6}
"""


@pytest.mark.parametrize("name, former, one", FORMER_SPELLINGS)
def test_a_former_spelling_reads_as_the_one(name, former, one):
    assert scenario_yaml(load_scenario(scenario_name=name, scenario_text=former)) == \
        scenario_yaml(load_scenario(scenario_name=name, scenario_text=one))


def test_the_spellings_say_what_they_mean():
    """The one spelling holds the part's absence (and the comparison above can fail)."""
    off = load_scenario(scenario_text="{disturbance: {enabled: false}, actuators: "
                                      "{lag_enabled: false}, controller: "
                                      "{lag_compensation_lead: 0.0}}")
    assert off.disturbance is None and off.actuators.lag_time_constant == 0.0
    assert off.controller.lag_compensation_lead is None and not off.actuators.has_lag
    on = load_scenario()
    assert on.disturbance is not None and on.actuators.has_lag and on.actuators.has_delay
    assert scenario_yaml(off) != scenario_yaml(on)


def test_the_shipped_scenarios_former_spelling_reads_as_they_are_written_now(tmp_path):
    path = tmp_path / "former.yaml"
    path.write_text(FORMER_PAPER_NOMINAL)
    former = load_scenario(filename=path, scenario_name="paper_nominal")
    assert scenario_yaml(former) == scenario_yaml(load_scenario(scenario_name="paper_nominal"))


#: (case of tests/data/loop_graphs.json, its shipped scenario, the one spelling).
ONE_SPELLING_CASES = [
    ("bare", "paper", "{controller: {lag_compensation_lead: null}, disturbance: null}"),
    ("no_actuator_lag", "paper", "{actuators: {lag_time_constant: 0.0}}"),
    ("no_actuator_delay", "paper", "{actuators: {delay: 0.0}}"),
    ("joint_stops", "inspector", "{joint_stops: {}}"),
    ("alone_joint_stops", "inspector", "{joint_stops: {}, controller: "
     "{lag_compensation_lead: null}, disturbance: null}"),
]


@pytest.mark.parametrize("case, name, text", ONE_SPELLING_CASES)
def test_the_one_spelling_builds_the_old_builders_graph(case, name, text):
    built, golden = graph(build(name, text)), stored(json.loads(DATA.read_text()), case)
    assert built["systems"] == golden["systems"]
    assert sorted(built["connections"]) == golden["connections"]


def _optional_fields_with_defaults(cls, path=""):
    """The dotted paths of the Optional fields of dataclass ``cls`` (recursively) whose
    default is not None."""
    found = []
    hints = typing.get_type_hints(cls)
    for field in dataclasses.fields(cls):
        hint = hints[field.name]
        default = (field.default if field.default is not dataclasses.MISSING
                   else field.default_factory() if field.default_factory
                   is not dataclasses.MISSING else None)
        options = typing.get_args(hint) if typing.get_origin(hint) is typing.Union else ()
        if type(None) in options and default is not None:
            found.append(f"{path}{field.name}")
        for option in options or (hint,):
            if isinstance(option, type) and dataclasses.is_dataclass(option):
                found += _optional_fields_with_defaults(option, f"{path}{field.name}.")
    return found


def test_scenario_yaml_writes_every_null_a_load_would_read_as_its_default():
    """A dump leaves null fields out; a load takes the default for them. scenario_yaml
    writes the top-level ones that default to a section, and there are no others."""
    assert sorted(_optional_fields_with_defaults(Scenario)) == sorted(
        OPTIONAL_SECTIONS_ON_BY_DEFAULT)


@pytest.mark.parametrize("name", ["paper", "paper_nominal", "wall_push_rotors"])
def test_a_scenario_yaml_loads_back_as_the_scenario(name):
    scenario = load_scenario(scenario_name=name)
    text = scenario_yaml(scenario, child_name="x")
    loaded = yaml_load_typed(schema=Scenario, data=text, child_name="x",
                             defaults=Scenario()).validate()
    assert scenario_yaml(loaded) == scenario_yaml(scenario)


def test_drakes_own_dump_would_turn_a_null_section_back_on():
    """Why scenario_yaml exists: Drake's dump of paper_nominal loads with a disturbance."""
    scenario = load_scenario(scenario_name="paper_nominal")
    loaded = yaml_load_typed(schema=Scenario, data=yaml_dump_typed(scenario),
                             defaults=Scenario())
    assert scenario.disturbance is None and loaded.disturbance is not None


def test_a_null_section_is_turned_on_by_any_of_its_fields():
    scenario = load_scenario(scenario_name="paper_nominal",
                             scenario_text="{disturbance: {sample_interval: 0.02}}")
    assert scenario.disturbance is not None and scenario.disturbance.sample_interval == 0.02


def test_string_choices_are_enums_written_as_their_values():
    scenario = load_scenario(scenario_name="wall_push",
                             scenario_text="{force_task: {force_source: observer}}")
    assert scenario.force_task.force_source is ForceSource.OBSERVER
    assert scenario.environment.contact_model is ContactModelName.POINT
    text = scenario_yaml(scenario)
    assert "force_source: observer" in text and "contact_model: point" in text
    with pytest.raises(BadInputError, match="force_task.force_source='camera' must be one "
                                            "of sensor, observer"):
        load_scenario(scenario_name="wall_push",
                      scenario_text="{force_task: {force_source: camera}}")
