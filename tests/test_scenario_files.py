"""A named entry of a scenarios (or sweeps) file loads as Drake's own typed load of the
whole file reads it (`yaml_load_typed(..., child_name=name)`): every shipped scenario and
sweep, and a file of templates, merge keys, an anchor used twice and tagged variants;
`load_named` has Drake parse the entry's own text (`entry_text`), not the file again."""

from pathlib import Path

import pytest
from pydrake.common.yaml import yaml_dump_typed, yaml_load_typed

from drake_aerial import yaml_input
from drake_aerial.experiments.sampling import SWEEPS_FILE, Sweep
from drake_aerial.scenario import SCENARIOS_FILE, Scenario
from drake_aerial.scenario_files import entry_text, load_named, named_entries

TEMPLATES = """\
_gains: &gains
  kp: [30.0, 31.0, 32.0]
  kv: [9.0, 9.5, 10.0]
_start: &start [1.25, -0.5, 0.75]
first:
  controller:
    <<: *gains
    kp: [20.0, 21.0, 22.0]
  initial_base_position: *start
  trajectory: !WaypointTrajectory
    times: [0.0, 1.5]
    positions: [[0.0, 0.0, 1.0], *start]
  duration: 1.5
second: &second
  controller: *gains
  initial_joints: [0.25, -0.125]
  log_period: 0.004
third:
  <<: *second
  random_seed: 7
"""


def _entries(path: Path) -> dict:
    return named_entries(yaml_input.parse(path.read_text(), str(path)), path)


def _drake(schema, path: Path, name: str) -> str:
    return yaml_dump_typed(yaml_load_typed(schema=schema, data=path.read_text(),
                                           child_name=name, defaults=schema()))


@pytest.mark.parametrize("schema, path", [(Scenario, Path(SCENARIOS_FILE)),
                                          (Sweep, Path(SWEEPS_FILE))])
def test_every_shipped_entry_loads_as_drake_reads_it_in_the_whole_file(schema, path):
    entries = _entries(path)
    assert entries
    for name in entries:
        assert yaml_dump_typed(load_named(schema, "entry", path, name)) == \
            _drake(schema, path, name), name


def test_templates_merges_aliases_and_tags_load_as_drake_reads_them(tmp_path):
    path = tmp_path / "scenarios.yaml"
    path.write_text(TEMPLATES)
    for name in ("first", "second", "third"):
        loaded = load_named(Scenario, "scenario", path, name)
        assert yaml_dump_typed(loaded) == _drake(Scenario, path, name), name
    third = load_named(Scenario, "scenario", path, "third")
    assert (third.controller.kp, third.random_seed) == ([30.0, 31.0, 32.0], 7)
    first = load_named(Scenario, "scenario", path, "first")
    assert first.controller.kp == [20.0, 21.0, 22.0] and first.controller.kv[2] == 10.0
    assert first.trajectory.positions[1] == [1.25, -0.5, 0.75]
    # The entry's text holds itself and the templates it uses, not the other entries.
    text = entry_text(_entries(path)["first"])
    assert "0.004" not in text and "random_seed" not in text
