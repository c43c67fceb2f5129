"""A rotor platform is drawn: one disc per rotor on the base body, at the rotor's position
with its axis along the thrust direction, colored by spin, with illustration role only;
the plant's dynamics (mass matrix, bias terms) are those without the drawing."""

import numpy as np
import pytest
from pydrake.geometry import Cylinder, Rgba, Role
from pydrake.math import RigidTransform, RollPitchYaw
from pydrake.systems.framework import DiagramBuilder

from drake_aerial.model import sdf
from drake_aerial.model.plant import add_plant_with_scene_graph
from drake_aerial.model.rotor_visuals import CCW_RGBA, CW_RGBA
from drake_aerial.scenario import load_scenario, resolve
from drake_aerial.simulation.diagram import build_diagram


@pytest.fixture(scope="module")
def paper_rotors():
    return build_diagram(load_scenario(scenario_name="paper_rotors"))


def _geometries(inspector, prefix: str) -> dict:
    return {inspector.GetName(g).split("::")[-1]: g for g in inspector.GetAllGeometryIds()
            if inspector.GetName(g).split("::")[-1].startswith(prefix)}


def test_each_rotor_has_a_disc_at_its_pose_with_illustration_role_only(paper_rotors):
    closed_loop = paper_rotors
    platform = closed_loop.scenario.platform
    plant, scene_graph = closed_loop.plant, closed_loop.scene_graph
    inspector = scene_graph.model_inspector()
    discs = _geometries(inspector, "rotor_")
    discs = {name: g for name, g in discs.items() if name.endswith("_disc")}
    assert sorted(discs) == sorted(f"rotor_{i}_disc" for i in range(platform.count))
    assert platform.count == 6
    base = plant.GetBodyByName(sdf.BASE_BODY)
    base_frame = plant.GetBodyFrameIdOrThrow(base.index())
    # The world poses the SceneGraph reports at the start, against the plant's base pose
    # and the platform's (base frame) rotor positions and directions.
    context = closed_loop.diagram.CreateDefaultContext()
    plant_context = plant.GetMyContextFromRoot(context)
    # a base pose whose rotation tells the frames apart
    plant.SetFreeBodyPose(plant_context, base,
                          RigidTransform(RollPitchYaw(0.3, -0.2, 0.5), [0.1, 0.2, 1.0]))
    query = scene_graph.get_query_output_port().Eval(
        scene_graph.GetMyContextFromRoot(context))
    X_WB = plant.EvalBodyPoseInWorld(plant_context, base)
    for i, rotor in enumerate(platform.rotors):
        g = discs[f"rotor_{i}_disc"]
        assert inspector.GetFrameId(g) == base_frame
        X_WG = query.GetPoseInWorld(g)
        np.testing.assert_allclose(X_WG.translation(), X_WB.multiply(rotor.position),
                                   atol=1e-12)
        # a Cylinder's axis is its z axis
        np.testing.assert_allclose(X_WG.rotation().matrix()[:, 2],
                                   X_WB.rotation().multiply(rotor.direction), atol=1e-12)
        shape = inspector.GetShape(g)
        assert isinstance(shape, Cylinder) and shape.length() < 0.1 * shape.radius()
        assert inspector.GetProximityProperties(g) is None
        assert inspector.GetPerceptionProperties(g) is None
        color = inspector.GetIllustrationProperties(g).GetProperty("phong", "diffuse")
        expected = CCW_RGBA if rotor.spin == 1 else CW_RGBA
        assert isinstance(color, Rgba) and color == expected
    assert {rotor.spin for rotor in platform.rotors} == {1, -1}  # both colors checked
    # Neighbouring discs do not overlap.
    radius = inspector.GetShape(discs["rotor_0_disc"]).radius()
    positions = platform.positions()
    gaps = np.linalg.norm(positions[:, None] - positions[None], axis=-1)
    assert 2 * radius < gaps[~np.eye(len(positions), dtype=bool)].min()
    assert inspector.NumGeometriesWithRole(Role.kProximity) == 0


def test_the_drawing_changes_no_dynamics(paper_rotors):
    scenario = paper_rotors.scenario
    parameters = resolve(scenario).parameters

    def plant_of(platform):
        plant, scene_graph = add_plant_with_scene_graph(
            DiagramBuilder(), parameters, url=resolve(scenario).model.url, platform=platform)
        return plant, scene_graph.model_inspector()
    drawn, drawn_inspector = plant_of(scenario.platform)
    bare, bare_inspector = plant_of(None)
    count = scenario.platform.count
    assert (drawn_inspector.NumGeometriesWithRole(Role.kIllustration)
            == bare_inspector.NumGeometriesWithRole(Role.kIllustration) + 2 * count)
    for role in (Role.kProximity, Role.kPerception):
        assert (drawn_inspector.NumGeometriesWithRole(role)
                == bare_inspector.NumGeometriesWithRole(role))
    assert (drawn.num_bodies(), drawn.num_positions()) == (bare.num_bodies(),
                                                           bare.num_positions())
    rng = np.random.default_rng(0)
    q = np.concatenate([[1.0, 0.0, 0.0, 0.0], rng.normal(size=drawn.num_positions() - 4)])
    v = rng.normal(size=drawn.num_velocities())
    values = []
    for plant in (drawn, bare):
        context = plant.CreateDefaultContext()
        plant.SetPositions(context, q)
        plant.SetVelocities(context, v)
        values.append((plant.CalcMassMatrix(context), plant.CalcBiasTerm(context),
                       plant.CalcGravityGeneralizedForces(context)))
    for with_rotors, without in zip(*values):
        np.testing.assert_array_equal(with_rotors, without)
