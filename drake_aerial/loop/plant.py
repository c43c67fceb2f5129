"""The plant step: the continuous MultibodyPlant with its SceneGraph (and what features
add to it), at the scenario's start, and the hover trim the actuators start at."""

from __future__ import annotations

import numpy as np

from drake_aerial.dynamics.decomposition import DynamicsDecomposition
from drake_aerial.loop.step import Step, always
from drake_aerial.model.parameters import AerialManipulatorParameters
from drake_aerial.model.plant import StateLayout, add_plant_with_scene_graph, make_plant


def initial_plant_state(resolved) -> tuple[np.ndarray, np.ndarray]:
    """The plant's (q, v) at t = 0 of a resolved scenario: base pose and joints at rest,
    but for the base's initial angular velocity."""
    scenario, R_WB = resolved.scenario, resolved.initial_rotation
    q = StateLayout.make_q(R_WB, scenario.initial_base_position, scenario.initial_joints)
    n = len(scenario.initial_joints)
    v = StateLayout.make_v(R_WB @ np.asarray(scenario.initial_base_angular_velocity, float),
                           np.zeros(3), np.zeros(n))
    return q, v


def hover_trim(controller_parameters: AerialManipulatorParameters, q) -> np.ndarray:
    """Hover trim at configuration q on the controller's model: F0 = the in-plane part of
    R0^T (m g e_z), and the torques that leave the shape at rest under it (eq. 3)."""
    p = controller_parameters
    decomposition = DynamicsDecomposition(make_plant(p), p.n)
    d = decomposition.evaluate(q, np.zeros(6 + p.n))
    weight_B = d.R_WB.T @ np.array([0.0, 0.0, d.m * p.gravity])
    F0 = np.array([weight_B @ p.z1, weight_B @ np.asarray(p.z1_perp)])
    F0_B = F0[0] * p.z1 + F0[1] * np.asarray(p.z1_perp)
    torques = d.shape_torques(np.zeros(3 + p.n), F0_B)
    return np.concatenate([F0, torques])


def add_plant(loop, with_additions: bool = True):
    """``plant`` and ``scene_graph`` (with the features' additions), their default
    positions the scenario's start; parts plant, scene_graph and initial_state. Publishes
    plant_state and body_poses, and controller_state (the state the controllers read: the
    plant's until a step replaces it)."""
    resolved = loop.resolved
    plant, scene_graph = add_plant_with_scene_graph(
        loop.builder, resolved.parameters, url=resolved.model.url,
        model_file=resolved.model.loaded, contact=loop.options.contact,
        additions=loop.plant_additions if with_additions else ())
    q0, v0 = initial_plant_state(resolved)
    plant.SetDefaultPositions(q0)
    loop.parts.update(plant=plant, scene_graph=scene_graph, initial_state=(q0, v0))
    loop.publish("plant_state", plant.get_state_output_port())
    loop.publish("body_poses", plant.get_body_poses_output_port())
    loop.publish("controller_state", plant.get_state_output_port())
    loop.log("plant_state")
    return plant


def _add(loop, scenario) -> None:
    add_plant(loop)
    loop.parts["trim"] = hover_trim(loop.resolved.controller_parameters,
                                    loop.parts["initial_state"][0])


#: The plant and the start; the trim is the controller model's hover at the start.
PLANT = Step("plant", always, _add)
