"""The closed loop's port graph, as golden data: for every shipped scenario and for cases
that turn each optional feature on alone and in its interactions, the top-level systems
in the order they were added, the loggers, and every connection (nested diagrams
included) as "system:output_port -> system:input_port".

tests/data/loop_graphs.json was written by the builder before it was split into feature
modules (`python tests/loop_graphs.py --write`, run on that code): the refactored builder
must wire exactly the same graph. Each case is stored as the connections it adds to and
removes from its base case, so the file reads as what each feature wires.
"""

import json
import sys
from pathlib import Path

from pydrake.systems.framework import Diagram

DATA = Path(__file__).resolve().parent / "data" / "loop_graphs.json"

#: Every optional feature off, in the former spellings (the ground of "a feature alone").
BARE = "controller: {lag_compensation_lead: 0.0}, disturbance: {enabled: false}"

#: case -> (shipped scenario, override text, with Meshcat, base case). The shipped
#: scenarios are cases too (their base: `paper`).
CASES = {
    "bare": ("paper", "{%s}" % BARE, False, "paper"),
    "alone_lag_compensation": ("paper", "{disturbance: {enabled: false}}", False, "bare"),
    "alone_disturbance": ("paper", "{controller: {lag_compensation_lead: 0.0}}", False,
                          "bare"),
    "alone_rotors": ("paper_rotors", "{%s}" % BARE, False, "bare"),
    "alone_compensation": ("paper_compensated", "{%s}" % BARE, False, "bare"),
    "alone_contact": ("wall_push", "{force_task: null, compensation: {force_observer: "
                      "false, torque_observer: false}, %s}" % BARE, False, "bare"),
    "alone_force_task": ("paper", "{force_task: {desired_force: 0.0}, %s}" % BARE, False,
                         "bare"),
    "bare_inspector": ("inspector", "{%s}" % BARE, False, "bare"),
    "alone_joint_stops": ("inspector", "{joint_stops: {enabled: true}, %s}" % BARE, False,
                          "bare_inspector"),
    "alone_meshcat": ("paper", "{%s}" % BARE, True, "bare"),
    "alone_base_frame": ("hexarotor_arm", "{platform: null, %s}" % BARE, False, "bare"),
    "alone_sensing": ("paper", "{sensors: {imu: {}, pose_sensor: {}, joint_encoders: {}, "
                      "estimator: {}}, %s}" % BARE, False, "bare"),
    "no_lag_compensation": ("paper", "{controller: {lag_compensation_lead: 0.0}}", False,
                            "paper"),
    "no_disturbance": ("paper", "{disturbance: {enabled: false}}", False, "paper"),
    "no_actuator_lag": ("paper", "{actuators: {lag_enabled: false}}", False, "paper"),
    "no_actuator_delay": ("paper", "{actuators: {delay_enabled: false}}", False, "paper"),
    "force_observer_only": ("paper", "{compensation: {force_observer: true}}", False,
                            "paper"),
    "joint_stops": ("inspector", "{joint_stops: {enabled: true}}", False, "inspector"),
    "meshcat": ("paper", "{}", True, "paper"),
    "meshcat_contact": ("wall_push", "{}", True, "wall_push"),
    "force_task_no_tool": ("paper", "{force_task: {desired_force: 0.0}}", False, "paper"),
    "tool_no_force_task": ("wall_push", "{force_task: null}", False, "wall_push"),
    "sensor_inertia": ("wall_push", "{environment: {sensor: {compensate_inertia: true, "
                       "filter_time_constant: 0.01, noise_standard_deviation: 0.1}}}",
                       False, "wall_push"),
    "observer_source": ("wall_push", "{force_task: {force_source: observer}}", False,
                        "wall_push"),
    "observer_source_estimate_only": (
        "wall_push", "{force_task: {force_source: observer}, compensation: "
        "{force_observer: false, torque_observer: false}}", False, "wall_push"),
    "rotors_compensated": ("paper_rotors", "{compensation: {force_observer: true, "
                           "torque_observer: true}}", False, "paper_rotors"),
    "rotors_no_delay": ("paper_rotors", "{actuators: {delay_enabled: false}}", False,
                        "paper_rotors"),
    "rotors_no_lag": ("paper_rotors", "{actuators: {lag_enabled: false}}", False,
                      "paper_rotors"),
    "rotors_no_lag_compensation": ("paper_rotors", "{controller: {lag_compensation_lead: "
                                   "0.0}}", False, "paper_rotors"),
    "rotors_compensated_no_delay": ("paper_rotors", "{actuators: {delay_enabled: false}, "
                                    "compensation: {force_observer: true}}", False,
                                    "paper_rotors"),
    "rotors_meshcat": ("paper_rotors", "{}", True, "paper_rotors"),
    "hexarotor_stops": ("hexarotor_arm", "{joint_stops: {enabled: true}}", False,
                        "hexarotor_arm"),
}
#: The quadrotor baseline's diagram shares the actuation (its own case).
QUADROTOR = "quadrotor_paper"


def connections(diagram: Diagram, prefix: str = "") -> list[str]:
    """Every connection of ``diagram`` and of the diagrams in it, sorted."""
    edges = []
    for (in_system, in_index), (out_system, out_index) in diagram.connection_map().items():
        edges.append(f"{prefix}{out_system.get_name()}:"
                     f"{out_system.get_output_port(out_index).get_name()} -> "
                     f"{prefix}{in_system.get_name()}:"
                     f"{in_system.get_input_port(in_index).get_name()}")
    for system in diagram.GetSystems():
        if isinstance(system, Diagram):
            edges += connections(system, f"{prefix}{system.get_name()}/")
    return sorted(edges)


def graph(closed_loop) -> dict:
    """{systems (top level, in the order added), loggers, connections} of a closed loop."""
    return {"systems": [s.get_name() for s in closed_loop.diagram.GetSystems()],
            "loggers": list(closed_loop.loggers),
            "connections": connections(closed_loop.diagram)}


def build_case(name: str):
    """The closed loop of case ``name`` (a shipped scenario, a CASES entry or QUADROTOR)."""
    if name == QUADROTOR:
        from drake_aerial.quadrotor.diagram import build_quadrotor_diagram
        from drake_aerial.scenario import load_scenario
        return build_quadrotor_diagram(load_scenario(scenario_name="paper"))
    scenario_name, text, meshcat, _ = CASES.get(name, (name, "{}", False, None))
    return build(scenario_name, text, meshcat)


def build(scenario_name: str, text: str = "{}", meshcat: bool = False):
    """The closed loop of a shipped scenario with ``text`` on top (and a Meshcat)."""
    from drake_aerial.scenario import load_scenario
    from drake_aerial.simulation.diagram import build_diagram
    kwargs = {}
    if meshcat:
        from drake_aerial.visualization.scene import start_meshcat
        kwargs["meshcat"] = start_meshcat()
    return build_diagram(load_scenario(scenario_name=scenario_name, scenario_text=text),
                         **kwargs)


def base_of(name: str) -> str | None:
    if name in CASES:
        return CASES[name][3]
    return None if name in ("paper", QUADROTOR) else "paper"


def stored(data: dict, name: str) -> dict:
    """The golden graph of case ``name``: its base's connections with its own added and
    removed."""
    entry = data[name]
    base = base_of(name)
    if base is None:
        edges = set(entry["connections"])
    else:
        edges = (set(stored(data, base)["connections"]) - set(entry["removed"])) \
            | set(entry["added"])
    return {"systems": entry["systems"], "loggers": entry["loggers"],
            "connections": sorted(edges)}


def write(names: list[str], data: dict | None = None) -> None:
    """Writes the entries of ``names`` (their base cases built too) into ``data`` (None:
    a new file) and the file."""
    graphs = {name: graph(build_case(name)) for name in names}
    for name in names:
        base = base_of(name)
        if base is not None and base not in graphs:
            graphs[base] = graph(build_case(base))
    data = {} if data is None else data
    for name in names:
        built, base = graphs[name], base_of(name)
        entry = {"systems": built["systems"], "loggers": built["loggers"]}
        if base is None:
            entry["connections"] = built["connections"]
        else:
            edges, base_edges = set(built["connections"]), set(graphs[base]["connections"])
            entry["added"] = sorted(edges - base_edges)
            entry["removed"] = sorted(base_edges - edges)
        data[name] = entry
    DATA.parent.mkdir(exist_ok=True)
    DATA.write_text(json.dumps(data, indent=1) + "\n")


if __name__ == "__main__" and sys.argv[1:] == ["--write"]:
    from drake_aerial.scenario import scenario_names
    write(scenario_names() + list(CASES) + [QUADROTOR])
    print(f"wrote {DATA}")
elif __name__ == "__main__" and sys.argv[1:2] == ["--add"]:
    write(sys.argv[2:], json.loads(DATA.read_text()))
    print(f"added {', '.join(sys.argv[2:])} to {DATA}")
