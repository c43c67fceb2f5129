"""The contact force on the tool: as a wrist force sensor at the tool's weld reads it
(``WristSensor``), as MultibodyPlant's contact results give it (``ToolContactForce``),
and the tool tip's position (``ToolTip``).

The wrist sensor reads MultibodyPlant's reaction force at the weld between the last link
and the tool. The weld's reaction F_CJc on the tool (child C) balances the tool's
Newton equation m a = F_contact + F_CJc + m g, so the force the tool transmits to the
link is -F_CJc = F_contact + m g - m a. The sensor reports -F_CJc - m g: the tool's known
weight is subtracted, its inertia is not. So the reading is the contact force exactly for
a massless tool, and at rest for any tool; a tool of mass m accelerating at a (its centre
of mass) reads m a less than the contact force. With ``compensate_inertia`` the reading
adds m a back (a from the plant's accelerations: an ideal accelerometer on the tool) and
is the contact force in motion too.
"""

import math

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.math import RigidTransform
from pydrake.multibody.math import SpatialAcceleration, SpatialForce, SpatialVelocity
from pydrake.multibody.plant import ContactResults
from pydrake.systems.framework import Diagram, DiagramBuilder, LeafSystem
from pydrake.systems.primitives import Adder, FirstOrderLowPassFilter, TrajectorySource
from pydrake.trajectories import PiecewisePolynomial

from drake_aerial.model.environment import (
    TOOL_BODY, TOOL_JOINT, ToolConfig, WristSensorConfig, tool_tip_in_tool_frame)

#: Separates the sensor noise's random stream from the disturbance's (same seed).
NOISE_STREAM = 2


class WristReading(LeafSystem):
    """The ideal wrist reading -F_CJc - m g in the world (see the module's docstring),
    plus m a with ``compensate_inertia`` (then with the inputs in brackets).

    .. pydrake_system::

        name: WristReading
        input_ports:
        - reaction_forces
        - body_poses
        - (body_spatial_velocities)
        - (body_spatial_accelerations)
        output_ports:
        - force_W
    """

    def __init__(self, plant, compensate_inertia: bool = False):
        super().__init__()
        tool = plant.GetBodyByName(TOOL_BODY)
        joint = plant.GetJointByName(TOOL_JOINT)
        self._joint = int(joint.index())
        self._body = int(tool.index())
        # Jc, the joint's frame on the tool, in the tool's body frame.
        self._R_TJc = joint.frame_on_child().GetFixedPoseInBodyFrame().rotation().matrix()
        gravity = np.asarray(plant.gravity_field().gravity_vector(), float)
        self._mass = tool.default_mass()
        self._weight = self._mass * gravity
        self._p_TCm = np.asarray(tool.default_com(), float)
        self._reaction = self.DeclareAbstractInputPort(
            "reaction_forces", AbstractValue.Make([SpatialForce()]))
        self._poses = self.DeclareAbstractInputPort(
            "body_poses", AbstractValue.Make([RigidTransform()]))
        self._compensate = compensate_inertia
        if compensate_inertia:
            self._velocities = self.DeclareAbstractInputPort(
                "body_spatial_velocities", AbstractValue.Make([SpatialVelocity()]))
            self._accelerations = self.DeclareAbstractInputPort(
                "body_spatial_accelerations", AbstractValue.Make([SpatialAcceleration()]))
        self.DeclareVectorOutputPort("force_W", 3, self._calc)

    def _calc(self, context, output):
        F_CJc_Jc = self._reaction.Eval(context)[self._joint].translational()
        R_WT = self._poses.Eval(context)[self._body].rotation().matrix()
        force = -(R_WT @ (self._R_TJc @ F_CJc_Jc)) - self._weight
        if self._compensate:
            A = self._accelerations.Eval(context)[self._body]
            w = self._velocities.Eval(context)[self._body].rotational()
            p = R_WT @ self._p_TCm   # the centre of mass from the tool's origin
            a = A.translational() + np.cross(A.rotational(), p) + np.cross(w, np.cross(w, p))
            force = force + self._mass * a
        output.SetFromVector(force)


class ToolContactForce(LeafSystem):
    """The sum of the contact forces on the tool, in the world, from MultibodyPlant's
    contact results (point contact and hydroelastic).

    .. pydrake_system::

        name: ToolContactForce
        input_ports:
        - contact_results
        output_ports:
        - force_W
    """

    def __init__(self, plant):
        super().__init__()
        tool = plant.GetBodyByName(TOOL_BODY)
        self._body = tool.index()
        self._geometries = set(plant.GetCollisionGeometriesForBody(tool))
        self._results = self.DeclareAbstractInputPort(
            "contact_results", AbstractValue.Make(ContactResults()))
        self.DeclareVectorOutputPort("force_W", 3, self._calc)

    def _calc(self, context, output):
        output.SetFromVector(tool_contact_force(self._results.Eval(context), self._body,
                                                self._geometries))


def tool_contact_force(results: ContactResults, body, geometries) -> np.ndarray:
    """The environment's force on the tool body ``body`` (whose collision geometries are
    ``geometries``) in ``results``, in the world (N)."""
    force = np.zeros(3)
    for i in range(results.num_point_pair_contacts()):
        info = results.point_pair_contact_info(i)
        if info.bodyB_index() == body:      # contact_force() acts on body B
            force += info.contact_force()
        elif info.bodyA_index() == body:
            force -= info.contact_force()
    for i in range(results.num_hydroelastic_contacts()):
        info = results.hydroelastic_contact_info(i)
        surface = info.contact_surface()
        F = info.F_Ac_W().translational()   # on the body of geometry M
        if surface.id_M() in geometries:
            force += F
        elif surface.id_N() in geometries:
            force -= F
    return force


class ToolTip(LeafSystem):
    """The tool tip's position in the world (``environment.tool_tip_in_tool_frame``).

    .. pydrake_system::

        name: ToolTip
        input_ports:
        - body_poses
        output_ports:
        - p_WTip
    """

    def __init__(self, plant, tool: ToolConfig):
        super().__init__()
        self._body = int(plant.GetBodyByName(TOOL_BODY).index())
        self._p_TTip = tool_tip_in_tool_frame(tool)
        self._poses = self.DeclareAbstractInputPort(
            "body_poses", AbstractValue.Make([RigidTransform()]))
        self.DeclareVectorOutputPort("p_WTip", 3, self._calc)

    def _calc(self, context, output):
        output.SetFromVector(self._poses.Eval(context)[self._body] @ self._p_TTip)


def noise_samples(config: WristSensorConfig, seed: int, duration: float) -> np.ndarray:
    """White Gaussian samples (N), one row (x, y, z) per noise_sample_period covering
    [0, duration] (a function of the seed only)."""
    count = int(math.floor(duration / config.noise_sample_period)) + 2
    rng = np.random.default_rng([int(seed), NOISE_STREAM])
    return config.noise_standard_deviation * rng.standard_normal((count, 3))


class WristSensor(Diagram):
    """wrist_reading -> [low-pass filter] -> [+ noise]: the wrist force sensor, the force
    the environment exerts on the tool as sensed at the weld, in the world (N). The
    bracketed inputs exist only with ``config.compensate_inertia``.

    .. pydrake_system::

        name: WristSensor
        input_ports:
        - reaction_forces
        - body_poses
        - (body_spatial_velocities)
        - (body_spatial_accelerations)
        output_ports:
        - contact_force_W
    """

    def __init__(self, *, plant, config: WristSensorConfig, seed: int = 0,
                 duration: float = 10.0):
        super().__init__()
        builder = DiagramBuilder()
        reading = builder.AddNamedSystem("wrist_reading", WristReading(
            plant, compensate_inertia=config.compensate_inertia))
        names = ["reaction_forces", "body_poses"]
        if config.compensate_inertia:
            names += ["body_spatial_velocities", "body_spatial_accelerations"]
        for name in names:
            builder.ExportInput(reading.GetInputPort(name), name)
        force = reading.GetOutputPort("force_W")
        if config.filter_time_constant > 0:
            low_pass = builder.AddNamedSystem("low_pass", FirstOrderLowPassFilter(
                config.filter_time_constant, 3))
            builder.Connect(force, low_pass.get_input_port())
            force = low_pass.get_output_port()
        if config.noise_standard_deviation > 0:
            samples = noise_samples(config, seed, duration)
            h = config.noise_sample_period
            noise = builder.AddNamedSystem("noise", TrajectorySource(
                PiecewisePolynomial.ZeroOrderHold(h * np.arange(len(samples)), samples.T)))
            adder = builder.AddNamedSystem("add_noise", Adder(2, 3))
            builder.Connect(force, adder.get_input_port(0))
            builder.Connect(noise.get_output_port(), adder.get_input_port(1))
            force = adder.get_output_port()
        builder.ExportOutput(force, "contact_force_W")
        builder.BuildInto(self)
