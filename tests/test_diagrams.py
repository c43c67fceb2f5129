"""The committed diagram graphs are current, and every block carries its paper name."""

import shutil
from pathlib import Path

import pytest

from drake_aerial.scenario import load_scenario
from drake_aerial.simulation.diagram import build_diagram
from drake_aerial.quadrotor.diagram import build_quadrotor_diagram
from drake_aerial.simulation.graphs import normalized_dot, paper_graphs, quadrotor_graphs

DIAGRAMS = Path(__file__).resolve().parent.parent / "diagrams"
BLOCKS = ["flat_output_trajectory", "flatness_inverse", "controller", "lag_compensator",
          "actuators", "disturbance", "input_mapping", "plant"]
CONTROLLER_BLOCKS = ["locked_controller", "shape_controller"]
QUADROTOR_BLOCKS = ["flat_output_trajectory", "quadrotor_reference", "geometric_controller",
                    "lag_compensator", "actuators", "disturbance", "input_mapping", "plant",
                    "scene_graph"]


@pytest.fixture(scope="module")
def graphs():
    scenario = load_scenario(scenario_name="paper")
    return {**paper_graphs(build_diagram(scenario)),
            **quadrotor_graphs(build_quadrotor_diagram(scenario))}


def test_committed_graphs_are_current(graphs):
    """Regenerate with `drake-aerial diagram --out diagrams/` when this fails."""
    for stem, dot in graphs.items():
        committed = (DIAGRAMS / f"{stem}.dot").read_text()
        assert committed == dot, f"diagrams/{stem}.dot is stale"
        assert (DIAGRAMS / f"{stem}.svg").exists()


def test_every_block_is_named_as_in_the_paper(graphs):
    for name in BLOCKS:
        assert f"name={name}<" in graphs["paper_closed_loop"].replace("\n", "<"), name
    for name in CONTROLLER_BLOCKS:
        assert f"name={name}" in graphs["paper_controller"], name
    for name in QUADROTOR_BLOCKS:
        assert f"name={name}<" in graphs["quadrotor_closed_loop"].replace("\n", "<"), name
    svg = (DIAGRAMS / "paper_closed_loop.svg").read_text()
    for name in BLOCKS:
        assert f"name={name}" in svg


def test_normalisation_removes_system_ids_only():
    a = 'digraph _12 {\nsubgraph cluster12diagram {\ns34in -> s7out; label="s1 _x s2"}'
    b = 'digraph _99 {\nsubgraph cluster99diagram {\ns5in -> s8out; label="s1 _x s2"}'
    assert normalized_dot(a) == normalized_dot(b)
    assert "aerial_manipulator_actuation" in normalized_dot("aerial_manipulator_actuation")


@pytest.mark.skipif(shutil.which("dot") is None, reason="Graphviz's dot is not installed")
def test_svg_renders(tmp_path):
    from drake_aerial.cli import main
    assert main(["diagram", "--out", str(tmp_path)]) == 0
    for stem in ("paper_closed_loop", "quadrotor_closed_loop"):
        assert (tmp_path / f"{stem}.svg").read_text().lstrip().startswith("<?xml")
