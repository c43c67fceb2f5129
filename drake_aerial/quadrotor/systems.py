"""The quadrotor baseline's Drake systems: ``quadrotor_reference`` (the base and arm
reference from the end-effector reference) and ``geometric_controller`` (Lee et al.'s
law on the base, computed torque on the joints), sampled and held at the control period.
"""

from __future__ import annotations

import numpy as np
from pydrake.systems.framework import BasicVector, LeafSystem

from drake_aerial.control.config import ControllerConfig
from drake_aerial.control.locked import (
    clamp_integral, feedback_acceleration, integral_rate, saturate)
from drake_aerial.dynamics.decomposition import DynamicsDecomposition
from drake_aerial.math.jet import Jet
from drake_aerial.model.parameters import AerialManipulatorParameters
from drake_aerial.model.layouts import command_layout
from drake_aerial.model.plant import StateLayout, make_plant
from drake_aerial.quadrotor.config import QuadrotorConfig
from drake_aerial.quadrotor.layouts import reference_layout
from drake_aerial.quadrotor.geometric import attitude_law, desired_attitude
from drake_aerial.quadrotor.reference import AXIS_TOLERANCE, QuadrotorReference
from drake_aerial.validation import BadInputError


def pack_reference(sample) -> np.ndarray:
    """The reference port (`quadrotor.layouts.reference_layout`) of a sample."""
    r = sample.r.derivatives()
    return reference_layout(r.shape[-1]).pack(
        p_c=sample.p_c.derivatives(), R_WB=sample.R_WB.derivatives(), r=r,
        w_WB_B=sample.w_WB_B, w_dot_WB_B=sample.w_dot_WB_B, residual=sample.residual)


def unpack_reference(vector: np.ndarray, n: int):
    """(p_c, R_WB, r (derivatives 0..2 each), Omega_d, its rate, residual) of the port."""
    layout = reference_layout(n)
    return tuple(layout.block(vector, name) for name in layout.names[:-1]) + (
        float(layout.block(vector, "residual")),)


class QuadrotorReferenceSource(LeafSystem):
    """The quadrotor platform's reference (quadrotor/reference.py) along the scenario's
    end-effector trajectory; depends on time only.

    .. pydrake_system::

        name: QuadrotorReferenceSource
        output_ports:
        - reference
    """

    def __init__(self, *, parameters: AerialManipulatorParameters, pose_trajectory,
                 joint_references, iterations: int, initial_theta: float | None = None,
                 axis_tolerance: float = AXIS_TOLERANCE):
        super().__init__()
        self._reference = QuadrotorReference(
            parameters=parameters, pose_trajectory=pose_trajectory,
            joint_references=joint_references, iterations=iterations,
            initial_theta=initial_theta, axis_tolerance=axis_tolerance)
        self._n = parameters.n
        self.DeclareVectorOutputPort("reference", reference_layout(self._n).size, self._calc,
                                     prerequisites_of_calc={self.time_ticket()})

    def _calc(self, context, output: BasicVector):
        output.SetFromVector(pack_reference(self._reference.evaluate(context.get_time())))


class GeometricController(LeafSystem):
    """Lee et al.'s geometric law on the base and computed torque on the joints, on the
    controller's (perturbed) model; the command has the paper platform's layout with the
    force along z1 held at zero: u = (0, f, tau0, tau_r): the thrust axis t is z1_perp
    (the base's z; reference.check_planar_arm), the heading axis u joint 1's, z1.

    .. pydrake_system::

        name: GeometricController
        input_ports:
        - plant_state
        - reference
        output_ports:
        - u

    The base torque and the joint torques are the controller model's inverse dynamics
    for the base's angular acceleration R alpha and the joints' r_d_ddot - k_r e -
    k_rdot e_dot, with the thrust f R t at the base origin (``_torques``).
    """

    def __init__(self, *, controller_parameters: AerialManipulatorParameters,
                 config: ControllerConfig, quadrotor: QuadrotorConfig, trim: np.ndarray):
        super().__init__()
        p = controller_parameters.validate()
        if config.control_period <= 0:
            raise BadInputError("the quadrotor baseline needs controller.control_period > 0 "
                                "(it is sampled like the paper platform's controllers)")
        self._n, self._config, self._quadrotor = p.n, config, quadrotor.validate()
        self._u = np.asarray(p.z1, float)
        self._t = np.asarray(p.z1_perp, float)
        self._g = np.array([0.0, 0.0, -p.gravity])
        self._plant = make_plant(p)
        self._context = self._plant.CreateDefaultContext()
        self._decomposition = DynamicsDecomposition(make_plant(p), p.n)
        self._m = p.total_mass
        self._layout = StateLayout(p.n)
        self._velocity_blocks = tuple(self._layout.velocities.slice(name)
                                      for name in ("w_WB_W", "v_WB_W", "rdot"))
        n = p.n
        self._state = self.DeclareVectorInputPort("plant_state", self._layout.size)
        self._reference = self.DeclareVectorInputPort("reference", reference_layout(n).size)
        self._command = self.DeclareDiscreteState(np.asarray(trim, float))
        self._integral = self.DeclareDiscreteState(3)
        self.DeclarePeriodicUnrestrictedUpdateEvent(config.control_period, 0.0, self._tick)
        self.DeclareStateOutputPort("u", self._command)

    def _torques(self, x, w_dot_W, force_W, r_ddot):
        """The base torque (world) and joint torques that give the base the angular
        acceleration ``w_dot_W`` and the joints ``r_ddot`` while the thrust ``force_W``
        acts at the base origin: M v_dot + C v - tau_g = tau with the base's linear
        acceleration unknown and its force row known (the controller's model)."""
        plant, context = self._plant, self._context
        plant.SetPositionsAndVelocities(context, x)
        M = plant.CalcMassMatrix(context)
        h = plant.CalcBiasTerm(context) - plant.CalcGravityGeneralizedForces(context)
        angular, linear, joints = self._velocity_blocks
        known = np.zeros(len(h))
        known[angular], known[joints] = w_dot_W, r_ddot
        a_B = np.linalg.solve(M[linear, linear], force_W - h[linear] - M[linear] @ known)
        base_acceleration = np.zeros(len(h))
        base_acceleration[linear] = a_B
        tau = M @ (known + base_acceleration) + h
        return tau[angular], tau[joints]

    def thrust_force(self, e_x, e_v, integral, p_ddot_d) -> np.ndarray:
        """The force the thrust makes, F_d - m g, with F_d the paper platform's locked law
        (39) at the COM error e_x, its rate e_v and the integral: the same gains,
        integral and saturation (control.locked; tests/test_quadrotor.py holds it to
        `locked_force`)."""
        config = self._config
        a_fb = feedback_acceleration(config, e_x, e_v, integral)
        a_fb = saturate(Jet.constant(a_fb, 0), config.acceleration_limit).value
        return self._m * (a_fb + p_ddot_d) - self._m * self._g

    def _tick(self, context, state):
        n, config, gains = self._n, self._config, self._quadrotor
        x = self._state.Eval(context)
        layout = self._layout
        q, v = layout.q(x), layout.v(x)
        p_c_d, R_d_ref, r_d, Omega_d, Omega_d_dot, _ = unpack_reference(
            self._reference.Eval(context), n)
        p, p_dot = self._decomposition.com_state(q, v)
        e_x = p - p_c_d[0]
        ki = np.asarray(config.ki, float)
        integral = context.get_discrete_state(self._integral).value()
        F = self.thrust_force(e_x, p_dot - p_c_d[1], integral, p_c_d[2])
        R = self._layout.rotation(q)
        R_d = desired_attitude(F, R_d_ref[0] @ self._u, self._u, self._t)
        command = attitude_law(R=R, Omega=R.T @ layout.velocities.block(v, "w_WB_W"), F=F,
                               R_d=R_d, Omega_d=Omega_d,
                               Omega_d_dot=Omega_d_dot, k_R=gains.k_R,
                               k_Omega=gains.k_Omega, t=self._t)
        r, r_dot = layout.positions.block(q, "r"), layout.velocities.block(v, "rdot")
        r_ddot = r_d[2] - gains.k_r * (r - r_d[0]) - gains.k_rdot * (r_dot - r_d[1])
        tau0_W, tau_r = self._torques(x, R @ command.alpha, command.thrust * (R @ self._t),
                                      r_ddot)
        u = command_layout(n).pack(F0_z1=0.0, F0_z1perp=command.thrust, tau0=R.T @ tau0_W,
                                   tau_r=tau_r)
        state.get_mutable_discrete_state(self._command).set_value(u)
        rate = integral_rate(integral, e_x, ki, config.integral_limit, config.integral_zone)
        state.get_mutable_discrete_state(self._integral).set_value(clamp_integral(
            integral + config.control_period * rate, ki, config.integral_limit))
