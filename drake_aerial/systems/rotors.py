"""The rotor platform as Drake systems (docs/design.md, "The rotor platform"):
``rotor_allocation`` ((F0, tau0) -> N thrusts, math.allocation), the motors (a
first-order lag per rotor, Drake's LinearSystem, started at the hover thrusts) and
RotorInputMapping (Drake's Propeller on the base, plus the joint torques and the
disturbance through InputMapping)."""

from __future__ import annotations

import numpy as np
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.multibody.plant import MultibodyPlant, Propeller, PropellerInfo
from pydrake.systems.framework import Diagram, DiagramBuilder, LeafSystem
from pydrake.systems.primitives import Demultiplexer, LinearSystem, MatrixGain, Multiplexer

from drake_aerial.math.allocation import STATUS_LAYOUT, Allocator
from drake_aerial.math.layout import Layout
from drake_aerial.model import sdf
from drake_aerial.model.layouts import command_layout, disturbance_layout
from drake_aerial.model.parameters import AerialManipulatorParameters
from drake_aerial.model.rotors import WRENCH_SIZE, PlatformConfig, allocation_matrix
from drake_aerial.systems.caching import object_value_producer
from drake_aerial.systems.input_mapping import base_wrench_infos, wrench_gain


def make_allocator(platform: PlatformConfig,
                   parameters: AerialManipulatorParameters) -> Allocator:
    """The platform's allocation for the model's z1 and z1_perp."""
    return Allocator(allocation_matrix(platform, parameters.z1, parameters.z1_perp),
                     *platform.thrust_bounds())


class RotorAllocation(LeafSystem):
    """(<F0, z1>, <F0, z1_perp>, tau0) -> the rotor thrusts (math.allocation).

    .. pydrake_system::

        name: RotorAllocation
        input_ports:
        - wrench
        output_ports:
        - thrusts
        - status

    ``status`` is (the allocation's status: 0 exact, 1 tau0 kept, 2 scaled; its scale s).

    Two forms with the same outputs. Without ``delay_steps`` the outputs are the
    allocation of the input (direct feedthrough). With ``delay_steps`` = N >= 1 and a
    ``period`` h, the input is the command before the actuators' delay of N periods, and
    the outputs are its allocation N periods ago: the allocation samples the input at
    each tick, when the delay line does, and holds N samples in its discrete state (a
    static map commutes with a pure delay: allocate(delayed command) = delayed
    allocation, sample for sample). The outputs are then state outputs, the allocation
    runs once per tick, and nothing of it runs at the integrator's derivative
    evaluations. Every held sample starts at the allocation of ``start``.
    """

    def __init__(self, allocator: Allocator, *, period: float = 0.0, delay_steps: int = 0,
                 start=None):
        super().__init__()
        self.allocator = allocator
        self.delay_steps = int(delay_steps) if period > 0 else 0
        count = allocator.B.shape[1]
        #: One held sample: the thrusts and the status port's (STATUS_LAYOUT).
        self._sample_layout = Layout.of(("thrusts", count), ("status", STATUS_LAYOUT.size))
        self._wrench = self.DeclareVectorInputPort("wrench", WRENCH_SIZE)
        if self.delay_steps == 0:
            # The allocation of the input, once per input value, in the context's cache
            # (both outputs read it).
            allocation = self.DeclareCacheEntry(
                description="allocation", value_producer=object_value_producer(
                    lambda context: self.allocator.allocate(self._wrench.Eval(context))),
                prerequisites_of_calc={self._wrench.ticket()})
            self.DeclareVectorOutputPort(
                "thrusts", count, lambda context, output: output.SetFromVector(
                    allocation.Eval(context).thrusts),
                prerequisites_of_calc={allocation.ticket()})
            self.DeclareVectorOutputPort(
                "status", STATUS_LAYOUT.size, lambda context, output: output.SetFromVector(
                    allocation.Eval(context).status_vector()),
                prerequisites_of_calc={allocation.ticket()})
            return
        first = self._sample(np.zeros(WRENCH_SIZE) if start is None else start)
        layout = self._sample_layout
        # The sample the outputs show, and the N - 1 younger ones (oldest first).
        self._held_thrusts = self.DeclareDiscreteState(layout.block(first, "thrusts"))
        self._held_status = self.DeclareDiscreteState(layout.block(first, "status"))
        self._pending = (self.DeclareDiscreteState(np.tile(first, self.delay_steps - 1))
                         if self.delay_steps > 1 else None)
        self.DeclarePeriodicDiscreteUpdateEvent(period, 0.0, self._tick)
        self.DeclareStateOutputPort("thrusts", self._held_thrusts)
        self.DeclareStateOutputPort("status", self._held_status)

    def _sample(self, w) -> np.ndarray:
        """The allocation of w as one held sample (``_sample_layout``)."""
        result = self.allocator.allocate(np.asarray(w, dtype=float))
        return self._sample_layout.pack(thrusts=result.thrusts,
                                        status=result.status_vector())

    def _tick(self, context, discrete_state) -> None:
        layout = self._sample_layout
        sample = self._sample(self._wrench.Eval(context))
        if self._pending is not None:  # shown: the oldest pending sample; the new one queued
            pending = context.get_discrete_state(self._pending).value()
            sample, younger = (pending[:layout.size],
                               np.concatenate([pending[layout.size:], sample]))
            discrete_state.set_value(self._pending, younger)
        discrete_state.set_value(self._held_thrusts, layout.block(sample, "thrusts"))
        discrete_state.set_value(self._held_status, layout.block(sample, "status"))

    def set_start(self, context, start) -> None:
        """Every held sample at the allocation of ``start`` (the sampled form)."""
        if self.delay_steps == 0:
            return
        layout = self._sample_layout
        sample = self._sample(start)
        context.SetDiscreteState(self._held_thrusts, layout.block(sample, "thrusts"))
        context.SetDiscreteState(self._held_status, layout.block(sample, "status"))
        if self._pending is not None:
            context.SetDiscreteState(self._pending, np.tile(sample, self.delay_steps - 1))


def motors(time_constants: np.ndarray, start: np.ndarray | None = None) -> LinearSystem:
    """x_dot = (f_cmd - x) / tau_i, y = x per rotor (FirstOrderLowPassFilter's dynamics),
    its default state ``start`` (the hover thrusts)."""
    inverse = np.diag(1.0 / np.asarray(time_constants, dtype=float))
    count = inverse.shape[0]
    system = LinearSystem(A=-inverse, B=inverse, C=np.eye(count), D=np.zeros((count, count)))
    if start is not None:
        system.configure_default_state(np.asarray(start, dtype=float))
    return system


def rotor_frame(position, direction) -> RigidTransform:
    """X_BP: a frame at ``position`` whose z axis is ``direction`` (Propeller's thrust
    axis)."""
    z = np.asarray(direction, dtype=float)
    helper = np.eye(3)[int(np.argmin(np.abs(z)))]
    x = np.cross(helper, z)
    x /= np.linalg.norm(x)
    return RigidTransform(RotationMatrix(np.column_stack([x, np.cross(z, x), z])),
                          np.asarray(position, dtype=float))


def propeller_infos(platform: PlatformConfig, base, p_BC=None) -> list:
    """One PropellerInfo per rotor: the command is the thrust (N), thrust_ratio 1, the
    drag moment -spin k_m / k_f per newton about the thrust axis. The rotor positions are
    in the controller's base frame C, at ``p_BC`` in the base body's frame (None: C is
    the body's frame)."""
    return [PropellerInfo(base, rotor_frame(
        r.position if p_BC is None else np.add(p_BC, r.position), r.direction), 1.0,
        r.moment_ratio) for r in platform.rotors]


class RotorInputMapping(Diagram):
    """The rotor thrusts on the base (Drake's Propeller), with the joint torques and the
    disturbance as InputMapping applies them.

    .. pydrake_system::

        name: RotorInputMapping
        input_ports:
        - thrusts
        - tau_r
        - disturbance
        - body_poses
        output_ports:
        - applied_spatial_force
        - actuation

    One Propeller carries the N rotors and, after them, InputMapping's six unit
    thrusters and moment generators along the base axes, which apply the disturbance's
    base wrench: one system and one force list per derivative evaluation (the same
    forces, in the same order, as the rotors' Propeller beside an InputMapping).
    """

    def __init__(self, *, plant: MultibodyPlant, parameters: AerialManipulatorParameters,
                 platform: PlatformConfig, base_body: str = sdf.BASE_BODY, p_BC=None):
        super().__init__()
        n = parameters.n
        base = plant.GetBodyByName(base_body).index()
        u, d = command_layout(n), disturbance_layout(n)
        builder = DiagramBuilder()
        # InputMapping's gain with u = (0, 0, 0, tau_r): (tau_r, d) -> (base wrench, joint
        # torques).
        D = wrench_gain(parameters)
        columns = np.r_[np.arange(u.size)[u.slice("tau_r")], u.size + np.arange(d.size)]
        stack = builder.AddNamedSystem("stack", Multiplexer([n, d.size]))
        gain = builder.AddNamedSystem("wrench_gain", MatrixGain(D[:, columns]))
        split = builder.AddNamedSystem("split", Demultiplexer([d.offset("tau_r"), n]))
        commands = builder.AddNamedSystem("commands", Multiplexer(
            [platform.count, d.offset("tau_r")]))
        rotors = builder.AddNamedSystem("rotors", Propeller(
            propeller_infos(platform, base, p_BC) + base_wrench_infos(base, p_BC)))
        builder.Connect(stack.get_output_port(), gain.get_input_port())
        builder.Connect(gain.get_output_port(), split.get_input_port())
        builder.Connect(split.get_output_port(0), commands.get_input_port(1))
        builder.Connect(commands.get_output_port(), rotors.get_command_input_port())
        builder.ExportInput(commands.get_input_port(0), "thrusts")
        builder.ExportInput(stack.get_input_port(0), "tau_r")
        builder.ExportInput(stack.get_input_port(1), "disturbance")
        builder.ExportInput(rotors.get_body_poses_input_port(), "body_poses")
        builder.ExportOutput(rotors.get_spatial_forces_output_port(), "applied_spatial_force")
        builder.ExportOutput(split.get_output_port(1), "actuation")
        builder.BuildInto(self)


__all__ = ["RotorAllocation", "RotorInputMapping", "make_allocator", "motors",
           "propeller_infos", "rotor_frame"]
