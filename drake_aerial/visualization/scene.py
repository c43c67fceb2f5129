"""Meshcat, the Drake way: a MeshcatVisualizer of the plant's illustration geometry, plus
an ``end_effector_paths`` system that draws the desired end-effector pose as a triad, the
reference path as a line and the actual path as it is flown; ``write_replay`` saves the
recorded run as Meshcat's self-contained ``StaticHtml()``.

The actual path is drawn in segments of SEGMENT_PERIOD whose ``visible`` property is
recorded at the time each segment ends, so the replay draws the path as it was flown
(Meshcat animations carry transforms and properties only, not new objects).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.geometry import (
    Cylinder, Meshcat, MeshcatParams, MeshcatVisualizer, MeshcatVisualizerParams, Rgba)
from pydrake.math import RigidTransform, RollPitchYaw, RotationMatrix
from pydrake.multibody.meshcat import ContactVisualizer, ContactVisualizerParams
from pydrake.systems.framework import LeafSystem

from drake_aerial.atomic import atomic_path
from drake_aerial.model import sdf

#: Meshcat path under which the end-effector paths and the desired triad live.
PREFIX = "/end_effector"
#: Publish period of the visualizers (s): binary-exact and a multiple of the control
#: period 1/1024 s, so their events fall on ticks the simulator stops at anyway.
PUBLISH_PERIOD = 1.0 / 64.0
#: Length of one drawn segment of the actual path (s).
SEGMENT_PERIOD = 0.25
#: Sample interval of the reference path line (s).
REFERENCE_SAMPLE_PERIOD = 0.01
REFERENCE_RGBA = Rgba(0.8, 0.0, 0.8, 1.0)   # magenta, as the dashed path of Fig. 4
ACTUAL_RGBA = Rgba(0.95, 0.55, 0.0, 1.0)    # orange
DESIRED_TRIAD_LENGTH, DESIRED_TRIAD_RADIUS = 0.12, 0.006
_AXIS_RGBA = (Rgba(0.9, 0.0, 0.0, 0.5), Rgba(0.0, 0.75, 0.0, 0.5), Rgba(0.0, 0.0, 0.9, 0.5))


def start_meshcat(port: int | None = None) -> Meshcat:
    """A Meshcat server bound to localhost (nothing listens on other interfaces)."""
    return Meshcat(MeshcatParams(host="localhost", port=port))


def _axis_transform(axis: int, length: float) -> RigidTransform:
    """Turns a cylinder (along z, centred) onto axis 0, 1 or 2, starting at the origin."""
    rpy = ([0.0, np.pi / 2, 0.0], [-np.pi / 2, 0.0, 0.0], [0.0, 0.0, 0.0])[axis]
    return RigidTransform(RollPitchYaw(rpy), 0.5 * length * np.eye(3)[axis])


class EndEffectorPaths(LeafSystem):
    """Draws the desired end-effector pose (a translucent triad), the reference path and
    the actual end-effector path in Meshcat.

    .. pydrake_system::

        name: EndEffectorPaths
        input_ports:
        - body_poses
        - R_WE_derivatives
        - p_WE_derivatives

    ``body_poses`` is the plant's output; the other two are the trajectory source's (only
    the values, the first 9 and 3 entries, are read). ``reference_path`` is the (3, N)
    polyline of the desired end-effector positions, drawn once at initialization.
    """

    def __init__(self, *, meshcat: Meshcat, plant, reference_path: np.ndarray,
                 publish_period: float = PUBLISH_PERIOD,
                 end_effector_frame: str = sdf.END_EFFECTOR_FRAME):
        super().__init__()
        self._meshcat = meshcat
        self._reference = np.asarray(reference_path, float)
        last = plant.GetFrameByName(end_effector_frame)
        self._last_body = last.body().index()
        self._X_LE = last.GetFixedPoseInBodyFrame()
        self._body_poses = self.DeclareAbstractInputPort(
            "body_poses", AbstractValue.Make([RigidTransform()]))
        self._R_desired = self.DeclareVectorInputPort("R_WE_derivatives", 45)
        self._p_desired = self.DeclareVectorInputPort("p_WE_derivatives", 15)
        self.DeclareInitializationPublishEvent(self._initialize)
        self.DeclarePeriodicPublishEvent(publish_period, 0.0, self._publish)
        # Drawing state lives here, not in the context: it is what has been sent to the
        # browser, which no context can roll back.
        self._segment: list[np.ndarray] = []
        self._segment_start = 0.0
        self._segments = 0
        #: (time, p_WE) of every drawn sample of the flown path.
        self.flown: list[tuple[float, np.ndarray]] = []

    def _initialize(self, context):
        meshcat = self._meshcat
        meshcat.Delete(PREFIX)
        # Meshcat's world triad would read as a second desired pose; the grid stays.
        meshcat.SetProperty("/Axes", "visible", False)
        X_WL = self._body_poses.Eval(context)[int(self._last_body)]
        camera, target = camera_pose(self._reference, (X_WL @ self._X_LE).translation())
        meshcat.SetCameraPose(camera, target)
        meshcat.SetLine(f"{PREFIX}/reference_path", self._reference, 2.0, REFERENCE_RGBA)
        for axis, rgba in enumerate(_AXIS_RGBA):
            path = f"{PREFIX}/desired/{'xyz'[axis]}"
            meshcat.SetObject(path, Cylinder(DESIRED_TRIAD_RADIUS, DESIRED_TRIAD_LENGTH), rgba)
            meshcat.SetTransform(path, _axis_transform(axis, DESIRED_TRIAD_LENGTH))
        self._segment, self._segment_start, self._segments = [], context.get_time(), 0
        self.flown = []

    def _publish(self, context):
        t = context.get_time()
        R = self._R_desired.Eval(context)[:9].reshape(3, 3)
        p = self._p_desired.Eval(context)[:3]
        X_WE_desired = RigidTransform(RotationMatrix(R), p)
        self._meshcat.SetTransform(f"{PREFIX}/desired", X_WE_desired, t)
        X_WL = self._body_poses.Eval(context)[int(self._last_body)]
        p_WE = (X_WL @ self._X_LE).translation()
        self.flown.append((t, p_WE))
        self._segment.append(p_WE)
        if t - self._segment_start >= SEGMENT_PERIOD - 1e-9:
            self._draw_segment(t)

    def FlushSegment(self, t: float) -> None:
        """Draws the samples not yet drawn (the run's last, partial segment)."""
        self._draw_segment(t)

    def _draw_segment(self, t: float) -> None:
        """The samples since the last segment (and its last point) as one polyline, hidden
        in the recording until time t."""
        if len(self._segment) >= 2:
            path = f"{PREFIX}/actual_path/{self._segments:05d}"
            self._meshcat.SetLine(path, np.array(self._segment).T, 2.0, ACTUAL_RGBA)
            self._meshcat.SetProperty(path, "visible", False, 0.0)
            self._meshcat.SetProperty(path, "visible", True, t)
            self._segments += 1
        self._segment = self._segment[-1:]
        self._segment_start = t


def camera_pose(path: np.ndarray, start: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """A camera (position, target) that frames the reference path and the start: from
    the front-left and above, at a distance of 1.2 times the framed extent."""
    points = np.column_stack([path, start])
    lo, hi = points.min(axis=1), points.max(axis=1)
    target = 0.5 * (lo + hi)
    extent = max(float(np.linalg.norm(hi - lo)), 0.8)
    direction = np.array([1.0, -1.5, 0.8]) / np.linalg.norm([1.0, -1.5, 0.8])
    return target + 1.2 * extent * direction, target


@dataclass
class Visualization:
    """The Meshcat blocks of a diagram."""
    meshcat: Meshcat
    visualizer: MeshcatVisualizer
    paths: EndEffectorPaths

    def start_recording(self) -> None:
        self.visualizer.StartRecording(set_transforms_while_recording=True)

    def finish_recording(self, final_time: float) -> None:
        """Draws the path's last segment, stops the recording and publishes it to the live
        browser as an animation."""
        self.paths.FlushSegment(final_time)
        self.visualizer.StopRecording()
        self.visualizer.PublishRecording()


def reference_path(pose_trajectory, duration: float) -> np.ndarray:
    """The desired end-effector positions over [0, duration], (3, N)."""
    count = max(2, int(np.ceil(duration / REFERENCE_SAMPLE_PERIOD)) + 1)
    times = np.linspace(0.0, duration, count)
    return np.array([pose_trajectory.pose(t, 0)[1].value for t in times]).T


def add_visualization(builder, *, meshcat: Meshcat, plant, scene_graph, source,
                      pose_trajectory, duration: float,
                      end_effector_frame: str = sdf.END_EFFECTOR_FRAME,
                      contact: bool = False) -> Visualization:
    """A MeshcatVisualizer of the illustration geometry and the end-effector paths,
    named ``meshcat_visualizer`` and ``end_effector_paths`` (``end_effector_frame``: its
    name in the plant); with ``contact``, Drake's ContactVisualizer of the plant's contact
    forces (``contact_visualizer``)."""
    params = MeshcatVisualizerParams(publish_period=PUBLISH_PERIOD)
    visualizer = MeshcatVisualizer.AddToBuilder(builder, scene_graph, meshcat, params)
    visualizer.set_name("meshcat_visualizer")
    paths = builder.AddNamedSystem("end_effector_paths", EndEffectorPaths(
        meshcat=meshcat, plant=plant,
        reference_path=reference_path(pose_trajectory, duration),
        end_effector_frame=end_effector_frame))
    builder.Connect(plant.get_body_poses_output_port(), paths.GetInputPort("body_poses"))
    for name in ("R_WE_derivatives", "p_WE_derivatives"):
        builder.Connect(source.GetOutputPort(name), paths.GetInputPort(name))
    if contact:
        ContactVisualizer.AddToBuilder(
            builder, plant, meshcat,
            ContactVisualizerParams(publish_period=PUBLISH_PERIOD)).set_name(
                "contact_visualizer")
    return Visualization(meshcat=meshcat, visualizer=visualizer, paths=paths)


def write_replay(visualization: Visualization, path: Path) -> Path:
    """Meshcat's self-contained HTML of the scene and the recorded animation, written
    atomically (call ``finish_recording`` first)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    with atomic_path(path) as tmp:
        Path(tmp).write_text(visualization.meshcat.StaticHtml())
    return path
