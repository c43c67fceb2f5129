"""Feature: a world to touch (model.environment: walls, pipes, a tool on the end
effector) and, with a tool, its wrist force sensor, the same force from the plant's
contact results and the tool tip's position (systems.wrist_sensor)."""

from __future__ import annotations

from drake_aerial.loop.step import Step
from drake_aerial.model.environment import add_environment
from drake_aerial.systems.wrist_sensor import ToolContactForce, ToolTip, WristSensor


def _config(loop):
    environment = loop.scenario.environment
    return environment if environment.enabled else None


def _configure(loop, environment) -> None:
    """The world in the plant, and a model file's collision geometry kept."""
    loop.options.contact = True
    loop.add_to_plant(lambda plant, names: add_environment(plant, environment,
                                                           names.end_effector_frame))


def _add(loop, environment) -> None:
    """With a tool: ``wrist_sensor`` (the force the environment exerts on the tool, in
    the world, as the sensor at the weld reads it, filtered and noisy if configured),
    ``contact_force`` (the same force from MultibodyPlant's contact results) and
    ``tool_tip``; publishes and logs contact_force_W (the sensor's),
    contact_force_true_W and tool_tip_W (part contact_ports: {name: output port})."""
    if environment.tool is None:
        return
    plant, scenario = loop.parts["plant"], loop.scenario
    sensor = loop.add("wrist_sensor", WristSensor(
        plant=plant, config=environment.sensor, seed=scenario.random_seed,
        duration=scenario.duration))
    loop.connect(plant.get_reaction_forces_output_port(),
                 sensor.GetInputPort("reaction_forces"))
    loop.connect(plant.get_body_poses_output_port(), sensor.GetInputPort("body_poses"))
    if environment.sensor.compensate_inertia:
        loop.connect(plant.get_body_spatial_velocities_output_port(),
                     sensor.GetInputPort("body_spatial_velocities"))
        loop.connect(plant.get_body_spatial_accelerations_output_port(),
                     sensor.GetInputPort("body_spatial_accelerations"))
    true_force = loop.add("contact_force", ToolContactForce(plant))
    loop.connect(plant.get_contact_results_output_port(),
                 true_force.GetInputPort("contact_results"))
    tip = loop.add("tool_tip", ToolTip(plant, environment.tool))
    loop.connect(plant.get_body_poses_output_port(), tip.GetInputPort("body_poses"))
    ports = {"contact_force_W": sensor.GetOutputPort("contact_force_W"),
             "contact_force_true_W": true_force.GetOutputPort("force_W"),
             "tool_tip_W": tip.GetOutputPort("p_WTip")}
    for name, port in ports.items():
        loop.publish(name, port)
        loop.log(name)
    loop.parts["contact_ports"] = ports


def _check(scenario, model) -> None:
    scenario.environment.validate()


#: Absent when the environment is empty.
CONTACT = Step("contact", _config, _add, configure=_configure, check=_check)
