"""InputMapping: the paper's input u = (F0, tau0, tau_r) plus a disturbance, onto the
plant's ``applied_spatial_force`` and ``actuation`` ports.

Built from Drake's C++ primitives only (a gain matrix and a `Propeller` set that turns a
base-frame wrench into an `ExternallyAppliedSpatialForce` at the current base pose): the
mapping is evaluated at every derivative evaluation of the integrator, and Python there
would dominate the run time.
"""

from __future__ import annotations

import numpy as np
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.multibody.plant import MultibodyPlant, Propeller, PropellerInfo
from pydrake.systems.framework import Diagram, DiagramBuilder
from pydrake.systems.primitives import Demultiplexer, MatrixGain, Multiplexer

from drake_aerial.model import sdf
from drake_aerial.model.layouts import command_layout, disturbance_layout
from drake_aerial.model.parameters import AerialManipulatorParameters


def wrench_gain(parameters: AerialManipulatorParameters) -> np.ndarray:
    """The matrix D with (force_B, torque_B, tau_r) = D (u, d).

    ``u`` is (<F0, z1>, <F0, z1_perp>, tau0, tau_r); ``d`` is (force on the base, torque on
    the base, joint torques), all in the base frame."""
    n = parameters.n
    u, d = command_layout(n), disturbance_layout(n)
    force, torque, joints = d.slice("force_B"), d.slice("torque_B"), d.slice("tau_r")
    D = np.zeros((d.size, u.size + d.size))
    D[force, u.offset("F0_z1")] = parameters.z1
    D[force, u.offset("F0_z1perp")] = parameters.z1_perp
    D[torque, u.slice("tau0")] = np.eye(3)
    D[joints, u.slice("tau_r")] = np.eye(n)
    D[:, u.size:] = np.eye(d.size)
    return D


def _axis_frame(axis: int, origin) -> RigidTransform:
    """A frame at ``origin`` whose z axis is the base's x, y or z axis."""
    z = np.eye(3)[axis]
    x = np.eye(3)[(axis + 1) % 3]
    return RigidTransform(RotationMatrix(np.column_stack([x, np.cross(z, x), z])),
                          np.zeros(3) if origin is None else np.asarray(origin, float))


def base_wrench_infos(base, p_BC=None) -> list:
    """Three unit thrusters (forces) and three unit moment generators (torques), each
    along one base axis, all at the base origin (or at ``p_BC``, the controller's base
    frame C in the base body's frame: model.base_frame): a Propeller of these applies the
    base wrench (force, torque) its six commands are, in base axes."""
    return ([PropellerInfo(base, _axis_frame(a, p_BC), 1.0, 0.0) for a in range(3)]
            + [PropellerInfo(base, _axis_frame(a, p_BC), 0.0, 1.0) for a in range(3)])


class InputMapping(Diagram):
    """Applies F0 (in span(z1, z1_perp)) and tau0 to the base at joint 1, and tau_r.

    .. pydrake_system::

        name: InputMapping
        input_ports:
        - u
        - disturbance
        - body_poses
        output_ports:
        - applied_spatial_force
        - actuation

    ``u`` is (<F0, z1>, <F0, z1_perp>, tau0, tau_r) with F0 and tau0 in the base frame.
    ``disturbance`` is (force on the base, torque on the base, joint torques), base frame,
    the force in all three directions (the unactuated one included). Both act at the base
    origin, which is joint 1 and the base COM (a model file's: at the controller's base
    frame C, ``p_BC`` in the base body's frame). ``body_poses`` is the plant's output;
    ``base_body`` the base's name in it.
    """

    def __init__(self, *, plant: MultibodyPlant, parameters: AerialManipulatorParameters,
                 base_body: str = sdf.BASE_BODY, p_BC=None):
        super().__init__()
        n = parameters.n
        base = plant.GetBodyByName(base_body).index()
        builder = DiagramBuilder()
        d = disturbance_layout(n)
        mux = builder.AddNamedSystem("stack", Multiplexer([command_layout(n).size, d.size]))
        gain = builder.AddNamedSystem("wrench_gain", MatrixGain(wrench_gain(parameters)))
        # The base wrench (force, torque) and the joint torques.
        split = builder.AddNamedSystem("split", Demultiplexer([d.offset("tau_r"), n]))
        wrench = builder.AddNamedSystem("base_wrench", Propeller(base_wrench_infos(base, p_BC)))
        builder.Connect(mux.get_output_port(), gain.get_input_port())
        builder.Connect(gain.get_output_port(), split.get_input_port())
        builder.Connect(split.get_output_port(0), wrench.get_command_input_port())
        builder.ExportInput(mux.get_input_port(0), "u")
        builder.ExportInput(mux.get_input_port(1), "disturbance")
        builder.ExportInput(wrench.get_body_poses_input_port(), "body_poses")
        builder.ExportOutput(wrench.get_spatial_forces_output_port(), "applied_spatial_force")
        builder.ExportOutput(split.get_output_port(1), "actuation")
        builder.BuildInto(self)
