"""Feature: the run drawn in Meshcat (visualization.scene), when build_diagram is given
a Meshcat."""

from __future__ import annotations

from drake_aerial.loop.step import Step
from drake_aerial.visualization.scene import add_visualization


def _add(loop, meshcat) -> None:
    """The visualizer of the plant's geometry, the end-effector paths and, with a world
    to touch, the contact forces (part visualization)."""
    resolved, parts = loop.resolved, loop.parts
    loop.parts["visualization"] = add_visualization(
        loop.builder, meshcat=meshcat, plant=parts["plant"],
        scene_graph=parts["scene_graph"], source=parts["flat_output_trajectory"],
        pose_trajectory=resolved.pose_trajectory, duration=loop.scenario.duration,
        end_effector_frame=resolved.names.end_effector_frame,
        contact=loop.options.contact)


#: Absent without a Meshcat.
MESHCAT = Step("meshcat", lambda loop: loop.meshcat, _add)
