"""Every compiled map against its readable definition, for arms of n = 1..6 joints, on
random inputs, to 1e-12 (relative to the size of the result), including the derivative
orders; the compiled COM against MultibodyPlant. The systems are exercised as the
simulator calls them (fixed input ports), so the glue is checked with the kernels."""

import numpy as np
import pytest
from pydrake.math import RotationMatrix
from pydrake.trajectories import PiecewiseQuaternionSlerp

from drake_aerial.control.config import ControllerConfig
from drake_aerial.control.layouts import shape_memory_layout
from drake_aerial.control.locked import clamp_integral, integral_rate, locked_force
from drake_aerial.control.shape import shape_evaluation
from drake_aerial.control.shape_kernel import tangent_map
from drake_aerial.dynamics.decomposition import DynamicsDecomposition
from drake_aerial.dynamics.decomposition_kernel import project
from drake_aerial.control import hybrid
from drake_aerial.math import so3, so3_kernels
from drake_aerial.math.jet_kernels import atan2_series, cross
from drake_aerial.math.jet import Jet
from drake_aerial.model.geometry_kernels import com_and_jacobian, com_state, geometry_constants
from drake_aerial.model.layouts import velocities_layout
from drake_aerial.model.plant import StateLayout, make_plant
from drake_aerial.planning.flatness import flat_output_to_y2, reference_from_y2
from drake_aerial.planning.drake_trajectories import (
    DrakeJointReference, DrakePoseTrajectory, hermite_spline)
from drake_aerial.planning.layouts import y2_layout
from drake_aerial.planning.trajectories import (
    FlatOutput, JointReference, ScrewTrajectory, WaypointTrajectory, evaluate_flat_output)
from drake_aerial.systems.flatness_inverse import FlatnessInverse, y2_derivatives
from drake_aerial.systems.locked_controller import LockedController
from drake_aerial.systems.shape_controller import ShapeController
from drake_aerial.systems.trajectory_source import _packed, compiled_flat_output
from helpers import ARMS, random_arm, random_config, random_rotation, random_rotation_jet

JOINTS = range(1, 7)
TOLERANCE = 1e-12
K = 5


def assert_close(actual, expected, what=""):
    actual, expected = np.asarray(actual, float), np.asarray(expected, float)
    assert actual.shape == expected.shape, what
    scale = max(1.0, float(np.abs(expected).max(initial=0.0)))
    error = float(np.abs(actual - expected).max(initial=0.0))
    assert error <= TOLERANCE * scale, f"{what}: {error:.3g} (scale {scale:.3g})"


def _joint_references(rng, count):
    return [JointReference(value=float(rng.normal()), amplitude=float(rng.uniform(0, 0.5)),
                           frequency=float(rng.uniform(0, 2)), phase=float(rng.normal()))
            for _ in range(count)]


@pytest.mark.parametrize("n", JOINTS)
def test_trajectory_kernels_match_the_jets(n):
    rng = np.random.default_rng(100 + n)
    joints = _joint_references(rng, n - 1)
    screw = ScrewTrajectory(radius=float(rng.uniform(0.5, 3)), angular_rate=float(rng.normal()),
                            handedness=1.0, climb_rate=float(rng.normal()),
                            offset=rng.normal(size=3).tolist(),
                            attitude_axis=rng.normal(size=3).tolist(),
                            attitude_rate=float(rng.normal()), attitude_phase=float(rng.normal()))
    waypoints = WaypointTrajectory(times=[0.0, 1.0, 2.5, 3.0],
                                   positions=rng.normal(size=(4, 3)).tolist(),
                                   rpy=[[0.0, 0.0, 0.0], rng.normal(size=3).tolist(),
                                        rng.normal(size=3).tolist(),
                                        rng.normal(size=3).tolist()])
    for trajectory in (screw, waypoints):
        compiled = compiled_flat_output(trajectory, joints)
        for t in np.concatenate([rng.uniform(-0.5, 3.5, 20), [0.0, 1.0, 3.0]]):
            assert_close(compiled(t), _packed(evaluate_flat_output(trajectory, joints, t)),
                         f"{type(trajectory).__name__} at t={t}")


@pytest.mark.parametrize("n", JOINTS)
def test_drake_trajectory_kernels_match_the_readable_jets(n):
    """PiecewisePolynomial positions and joints, slerp and quaternion-spline attitudes:
    the compiled tables against Drake's own EvalDerivative through the readable jets."""
    rng = np.random.default_rng(200 + n)
    times = np.cumsum(np.concatenate([[0.0], rng.uniform(0.8, 1.5, 3)]))
    position = hermite_spline(times, _smooth_samples(rng, times, 3))
    rotations = [RotationMatrix(random_rotation(rng))]
    for _ in times[1:]:  # turning at about 1 rad/s, so the 4th derivatives stay O(1)
        rotations.append(rotations[-1] @ RotationMatrix(so3.exp_so3(rng.normal(size=3))))
    quaternions = hermite_spline(times, _smooth_samples(rng, times, 4, offset=[1, 0, 0, 0]))
    joints = _joint_references(rng, n - 1)
    if n > 1:  # the first joint a spline, the others sinusoids
        joints[0] = DrakeJointReference(hermite_spline(times, _smooth_samples(rng, times, 1)))
    for rotation in (PiecewiseQuaternionSlerp(times.tolist(), rotations), quaternions):
        pose = DrakePoseTrajectory(position, rotation, min_continuity=0)
        compiled = compiled_flat_output(pose, joints)
        for t in np.concatenate([rng.uniform(times[0] - 0.5, times[-1] + 0.5, 20), times]):
            assert_close(compiled(t), _packed(evaluate_flat_output(pose, joints, t)),
                         f"{type(rotation).__name__} at t={t}")


def _smooth_samples(rng, times, size, offset=0.0):
    """Derivatives 0..4 at the times of offset + a sin(w t + phase) (random a, w, phase per
    component): the knots of a trajectory as smooth ones are (well-conditioned splines)."""
    a, w, phase = rng.uniform(0.2, 1, size), rng.uniform(0.5, 1.5, size), rng.normal(size=size)
    samples = np.array([[a * w**k * np.sin(w * t + phase + k * np.pi / 2) for k in range(K)]
                        for t in times])
    samples[:, 0] += offset
    return samples


def _flat_output(rng, n):
    return FlatOutput(t=0.3, R_t=random_rotation_jet(rng, order=4),
                      p_t=Jet.from_derivatives(rng.normal(size=(K, 3))),
                      r_rest=Jet.from_derivatives(rng.normal(size=(K, n - 1))))


def _fixed(system, context, **values):
    for name, value in values.items():
        system.GetInputPort(name).FixValue(context, np.ravel(value))


@pytest.mark.parametrize("geometry", sorted(ARMS))
@pytest.mark.parametrize("n", JOINTS)
def test_flatness_inverse_kernels_match_proposition1_and_theorem1(n, geometry):
    """The FlatnessInverse's y2 port (Proposition 1) and its Reference (Theorem 1)."""
    rng = np.random.default_rng(200 + n)
    parameters = ARMS[geometry](rng, n)
    for _ in range(10):
        flat = _flat_output(rng, n)
        branches = rng.uniform(-10, 10, size=2)
        inverse = FlatnessInverse(parameters=parameters, initial_r1a=branches[0],
                                  initial_phi=branches[1])
        context = inverse.CreateDefaultContext()
        _fixed(inverse, context, y1_derivatives=np.concatenate([
            flat.R_t.derivatives().ravel(), flat.p_t.derivatives().ravel(),
            flat.r_rest.derivatives().ravel()]))
        y2 = flat_output_to_y2(parameters, flat, r1a_branch=branches[0])
        assert_close(inverse.GetOutputPort("y2_derivatives").Eval(context),
                     y2_derivatives(y2), "y2")
        expected = reference_from_y2(parameters, y2, time=0.0, phi_branch=branches[1])
        actual = inverse.reference(context)
        for name in ("p_WB", "R_WB", "r", "w_WB_B", "v_WB_W", "rdot", "wdot_WB_B", "a_WB_W",
                     "rddot", "F0", "F0_B", "margin_tilt", "margin_force"):
            assert_close(getattr(actual, name), getattr(expected, name), name)
        assert_close(actual.phi.c, expected.phi.c, "phi")


@pytest.mark.parametrize("geometry", sorted(ARMS))
@pytest.mark.parametrize("n", JOINTS)
def test_compiled_com_matches_the_plant(n, geometry):
    rng = np.random.default_rng(300 + n)
    parameters = ARMS[geometry](rng, n)
    plant = make_plant(parameters)
    context = plant.CreateDefaultContext()
    constants = geometry_constants(parameters, so3.TILT_MARGIN_MIN)
    for _ in range(20):
        x = _random_state(rng, n)
        plant.SetPositionsAndVelocities(context, x)
        p, p_dot = com_state(x, constants)
        assert_close(p, plant.CalcCenterOfMassPositionInWorld(context), "p")
        assert_close(p_dot, plant.CalcCenterOfMassTranslationalVelocityInWorld(context),
                     "p_dot")


@pytest.mark.parametrize("geometry", sorted(ARMS))
@pytest.mark.parametrize("n", JOINTS)
def test_com_and_its_jacobian_match_the_plant(n, geometry):
    """The shape law's COM and COM Jacobian (joint columns, base frame) against
    MultibodyPlant's."""
    rng = np.random.default_rng(350 + n)
    parameters = ARMS[geometry](rng, n)
    decomposition = DynamicsDecomposition(make_plant(parameters), n)
    constants = geometry_constants(parameters, so3.TILT_MARGIN_MIN)
    for _ in range(20):
        x = _random_state(rng, n)
        _, _, p_com_W, J_c = decomposition.plant_terms_of_state(x)
        p, J = com_and_jacobian(x, constants)
        assert_close(p, p_com_W, "p_com_W")
        assert_close(J, J_c, "J_c")


def _random_state(rng, n):
    q = StateLayout.make_q(random_rotation(rng), rng.normal(size=3), rng.normal(size=n))
    return np.concatenate([q, rng.normal(size=velocities_layout(n).size)])


def _random_y2(rng, n):
    """A y2 port value: random COM derivatives, R0l,d a rotation jet, random r_f,d."""
    R0l = random_rotation_jet(rng, order=4)
    return y2_layout(n).pack(rng.normal(size=(K, 3)), R0l.derivatives(),
                             rng.normal(size=(K, n)))


@pytest.mark.parametrize("n", JOINTS)
def test_locked_kernel_matches_eq_39(n):
    """The LockedController's F_d port and integral update against locked_force etc.,
    with every ControllerConfig field drawn (helpers.random_config: a gain read in the
    wrong place, or not read, fails here), with and without the saturation, inside and
    outside the integral's zone."""
    rng = np.random.default_rng(400 + n)
    parameters = random_arm(rng, n)
    decomposition = DynamicsDecomposition(make_plant(parameters), n)
    for _ in range(12):
        config = random_config(rng, ControllerConfig, n)
        locked = LockedController(controller_parameters=parameters, config=config)
        context = locked.CreateDefaultContext()
        x, y2 = _random_state(rng, n), _random_y2(rng, n)
        y2[6:9] += [0.0, 0.0, 20.0]   # keep F_d - m g away from Theorem 1's singularity
        integral = rng.normal(size=3) * 0.1
        context.SetDiscreteState(integral)
        _fixed(locked, context, plant_state=x, y2_derivatives=y2)
        layout = StateLayout(n)
        q, v = layout.q(x), layout.v(x)
        p, p_dot = decomposition.com_state(q, v)
        R_WB = layout.rotation(q)
        p_d = y2_layout(n).block(y2, "p")
        R0l_d = Jet.from_derivatives(y2_layout(n).block(y2, "R0l", (3, 3)))
        expected = locked_force(
            parameters, config, m=decomposition.m, p=p, p_dot=p_dot, R_WB=R_WB,
            w_WB_B=R_WB.T @ layout.velocities.block(v, "w_WB_W"), p_d=p_d, R0l_d=R0l_d,
            integral=integral)
        assert_close(locked.GetOutputPort("F_d_derivatives").Eval(context),
                     expected.derivatives().ravel(), "F_d")
        ki = np.asarray(config.ki)
        rate = integral_rate(integral, p - p_d[0], ki, config.integral_limit,
                             config.integral_zone)
        h = config.control_period
        next_integral = clamp_integral(integral + h * rate, ki, config.integral_limit)
        # What the system's periodic update applies (on its own constants).
        actual_rate, actual_next = locked._integral_step(context, integral)
        assert_close(actual_rate, rate, "integral rate")
        assert_close(actual_next, next_integral, "integral")


@pytest.mark.parametrize("n", JOINTS)
def test_decomposition_kernel_matches_the_readable_projection(n):
    rng = np.random.default_rng(500 + n)
    parameters = random_arm(rng, n)
    decomposition = DynamicsDecomposition(make_plant(parameters), n)
    for _ in range(10):
        x = _random_state(rng, n)
        layout = StateLayout(n)
        q, v = layout.q(x), layout.v(x)
        d = decomposition.evaluate(q, v)
        c, S_E, M, C_mu, mu = project(d.R_WB, layout.positions.block(q, "p_WB"), v,
                                      *decomposition.plant_terms_of_state(x))
        for name, actual in (("c", c), ("S_E", S_E), ("M", M), ("C_mu", C_mu), ("mu", mu)):
            assert_close(actual, getattr(d, name), name)


@pytest.mark.parametrize("n", JOINTS)
def test_shape_kernel_matches_the_readable_evaluation(n):
    """ShapeController.Evaluate (one compiled call on the plant's terms) against
    control.shape.shape_evaluation: desired attitude (17)-(18) with its rates and caps,
    phi, the lifted quaternion on both branches, the law (27) and the joint integral,
    with every ControllerConfig field drawn (helpers.random_config)."""
    rng = np.random.default_rng(600 + n)
    parameters = random_arm(rng, n)
    decomposition = DynamicsDecomposition(make_plant(parameters), n)
    for _ in range(12):
        config = random_config(rng, ControllerConfig, n)   # every field drawn
        shape = ShapeController(controller_parameters=parameters, config=config)
        context = shape.CreateDefaultContext()
        x, y2 = _random_state(rng, n), _random_y2(rng, n)
        F_d = rng.normal(size=9) * 5 + np.array([0, 0, 20.0] + [0.0] * 6)
        memory = shape_memory_layout(n).pack(
            q_reference=rng.normal(size=4), phi_branch=rng.uniform(-10, 10),
            joint_integral=rng.normal(size=n) * 0.1)
        context.SetDiscreteState(shape.memory_state_index(), memory)
        _fixed(shape, context, plant_state=x, y2_derivatives=y2, F_d_derivatives=F_d)
        for integrate in (False, True):
            actual = shape.Evaluate(context, integrate=integrate)
            command, diagnostics, next_memory = shape_evaluation(
                parameters, config, decomposition, x, y2, F_d, memory, integrate=integrate)
            assert_close(actual.command, command, "command")
            assert_close(actual.diagnostics, diagnostics, "diagnostics")
            assert_close(actual.memory, next_memory, "memory")


def test_tangent_map_kernel_matches_lemma1_rate_gradient():
    """The shape law's a(R0) and its rate (phi_dot = a^T w0, the tangent map (10))
    against so3's closed forms (which tests/test_shape_law.py checks by finite
    differences); the compiled cross product against numpy's."""
    rng = np.random.default_rng(650)
    for _ in range(100):
        z1 = rng.normal(size=3)
        z1 /= np.linalg.norm(z1)
        R0, w0 = random_rotation(rng), rng.normal(size=3)
        if 1.0 + z1 @ R0 @ z1 < 0.2:     # away from Lemma 1's singularity
            continue
        a, a_dot = tangent_map(R0, w0, z1)
        assert_close(a, so3.lemma1_rate_gradient(R0, z1), "a")
        assert_close(a_dot, so3.lemma1_rate_gradient_dot(R0, w0, z1), "a_dot")
        u, v = rng.normal(size=3), rng.normal(size=3)
        assert_close(cross(u, v), np.cross(u, v), "cross")


def test_so3_kernels_match_the_readable_maps():
    rng = np.random.default_rng(700)
    z = np.array([0.0, -1.0, 0.0])
    x = so3.unit_perpendicular(z)
    for _ in range(200):
        R = random_rotation(rng)
        assert_close(so3_kernels.quaternion_wxyz(R), so3.quaternion_wxyz(R), "quaternion")
        reference = rng.normal(size=4)
        q = so3_kernels.lifted_quaternion(R, reference)
        assert_close(q, hybrid.lifted_quaternion(R, reference), "lifted")
        assert_close(so3_kernels.exponential_coordinates(q),
                     hybrid.exponential_coordinates(q), "xi")
        assert_close(so3_kernels.rotation_from_quaternion(reference),
                     so3.rotation_from_quaternion(reference), "R(q)")
        branch = rng.uniform(-10, 10)
        theta, _ = so3_kernels.lemma1_angle(R, z, x, np.cross(z, x), branch, 1e-9)
        assert_close(theta, so3.lemma1_decompose(R, z, theta_branch=branch)[1], "theta")
    for _ in range(50):   # Lemma 1 on series
        R = random_rotation_jet(rng, order=4)
        R_l, sin_theta, cos_theta, _ = so3_kernels.lemma1_parts(
            R.c, z, x, np.cross(z, x), 1e-9)
        expected_R_l, expected_theta = so3.lemma1_decompose(R, z)
        assert_close(R_l, expected_R_l.c, "R_l")
        assert_close(atan2_series(sin_theta, cos_theta, float(expected_theta.value)),
                     expected_theta.c, "theta series")


def test_proposition1_runs_once_per_time_and_input(monkeypatch):
    """Every output of the FlatnessInverse (the reference, the feed-forward, y2, the
    margins) and the branch update at one context: one compiled Proposition 1 and one
    Theorem 1, as its docstring says."""
    from drake_aerial.planning import flatness_kernels
    rng = np.random.default_rng(800)
    parameters = random_arm(rng, 3)
    flat = _flat_output(rng, 3)
    inverse = FlatnessInverse(parameters=parameters)
    context = inverse.CreateDefaultContext()
    _fixed(inverse, context, y1_derivatives=np.concatenate([
        flat.R_t.derivatives().ravel(), flat.p_t.derivatives().ravel(),
        flat.r_rest.derivatives().ravel()]))
    calls = {"proposition1": 0, "theorem1": 0}
    for name in calls:
        def counted(*args, _kernel=getattr(flatness_kernels, name), _name=name):
            calls[_name] += 1
            return _kernel(*args)
        monkeypatch.setattr(flatness_kernels, name, counted)
    for port in range(inverse.num_output_ports()):
        inverse.get_output_port(port).Eval(context)
    inverse._update_branches(context, context.Clone().get_mutable_state())
    assert calls == {"proposition1": 1, "theorem1": 1}


def test_the_products_on_work_arrays_are_the_series_of_the_products():
    """The jets' products that write into work arrays (or read a factor transposed) are
    the Taylor coefficients of the products of polynomial matrices, by numpy's own
    polynomial products entry by entry."""
    from drake_aerial.math.jet_kernels import (
        cauchy_matvec_transposed, rotation_product_into, transposed_product_entry)
    rng = np.random.default_rng(7)
    eps = np.finfo(float).eps
    for count in (1, 2, 5):
        A, B = rng.normal(size=(2, count, 3, 3))
        b = rng.normal(size=(count, 3))

        def product(P, Q, transposed):
            """P(t) Q(t) (or P^T Q) to order count - 1 by np.convolve, and the rounding
            bound of a sum of n = 3 count products: n eps times the sum of their sizes."""
            P = P.transpose(0, 2, 1) if transposed else P
            value = np.zeros((count, 3, Q.shape[2]))
            size = np.zeros_like(value)
            for r in range(3):
                for t in range(Q.shape[2]):
                    for s in range(3):
                        value[:, r, t] += np.convolve(P[:, r, s], Q[:, s, t])[:count]
                        size[:, r, t] += np.convolve(abs(P[:, r, s]), abs(Q[:, s, t]))[:count]
            return value, 2 * 3 * count * eps * size

        out = np.full((count, 3, 3), np.nan)
        rotation_product_into(A, B, out)
        expected, bound = product(A, B, False)
        assert np.all(abs(out - expected) <= bound)
        expected, bound = product(A, b[:, :, None], True)
        actual = cauchy_matvec_transposed(A, b)
        assert np.all(abs(actual - expected[:, :, 0]) <= bound[:, :, 0])
        expected, bound = product(A, B, True)
        entries = np.array([[[transposed_product_entry(A, B, k, r, t) for t in range(3)]
                             for r in range(3)] for k in range(count)])
        assert np.all(abs(entries - expected) <= bound)


def _locked_force_by_whole_series(constants, p, p_dot, p_d, R0l_d, R_WB, w_WB_B, integral):
    """Eq. (39) with its derivatives as the whole series' kernels compute it, each order
    from the start: the saturation by jet_kernels' cauchy_dot, square_root, reciprocal
    and scale, F0 by flatness_kernels.base_force at counts 1 and 2."""
    from drake_aerial.control.layouts import LOCKED
    from drake_aerial.control.locked_kernel import integral_rate as integral_rate_kernel
    from drake_aerial.math.jet_kernels import (
        cauchy_dot, reciprocal, rotate, scale, square_root)
    from drake_aerial.planning.flatness_kernels import base_force
    c = constants
    m, limit = c[LOCKED.m], c[LOCKED.acceleration_limit]
    kp, kv, ki = (c[getattr(LOCKED, name): getattr(LOCKED, name) + 3]
                  for name in ("kp", "kv", "ki"))
    z1, z1_perp = c[LOCKED.z1: LOCKED.z1 + 3], c[LOCKED.z1_perp: LOCKED.z1_perp + 3]
    gravity_force = c[LOCKED.gravity_force: LOCKED.gravity_force + 3]
    g_W, margin_min = c[LOCKED.g_W: LOCKED.g_W + 3], c[LOCKED.margin_min]

    def force(feedback, p_d_ddot):
        count = feedback.shape[0]
        factorials = np.array([1.0, 1.0, 2.0])[:count, None]
        a = np.concatenate([feedback[:1], feedback[1:] / factorials[1:]])
        if np.isfinite(limit):
            d = cauchy_dot(a, a) / (limit * limit)
            d[0] += 1.0
            a = scale(reciprocal(square_root(d)), a)
        return m * (a + np.concatenate([p_d_ddot[:1], p_d_ddot[1:] / factorials[1:]]))

    p_e, p_e_dot = p - p_d[0], p_dot - p_d[1]
    z_dot = integral_rate_kernel(integral, p_e, ki, c[LOCKED.integral_limit],
                                 c[LOCKED.integral_zone])
    feedback = np.zeros((3, 3))
    feedback[0] = -kp * p_e - kv * p_e_dot - ki * integral
    result = base_force(R0l_d[:1].copy(), force(feedback[:1], p_d[2:3]), z1, z1_perp,
                        gravity_force, margin_min)
    if result[4] < margin_min:
        return np.zeros((3, 3)), result[4], z_dot
    p_ddot = rotate(R_WB, result[3][0]) / m + g_W
    feedback[1] = -kp * p_e_dot - kv * (p_ddot - p_d[2]) - ki * z_dot
    F0_B = base_force(R0l_d[:2].copy(), force(feedback[:2], p_d[2:4]), z1, z1_perp,
                      gravity_force, margin_min)[3]
    p_dddot = rotate(R_WB, cross(w_WB_B, F0_B[0]) + F0_B[1]) / m
    z_ddot = np.where(z_dot == 0.0, 0.0, p_e_dot)
    feedback[2] = -kp * (p_ddot - p_d[2]) - kv * (p_dddot - p_d[3]) - ki * z_ddot
    F_d = force(feedback, p_d[2:5])
    F_d[2] *= 2.0
    return F_d, result[4], z_dot


@pytest.mark.parametrize("limit", [8.0, 0.5, np.inf])
def test_locked_law_order_by_order_is_the_whole_series_bit_for_bit(limit):
    """The compiled locked law computes each order's coefficients once; a coefficient of
    a series is a sum over the lower ones only, so it must equal, to the bit, the law
    computed with the whole series' kernels at each order (the same sums in the same
    order), saturated or not, with the integral held on some axes."""
    from drake_aerial.control.locked_kernel import locked_constants
    from drake_aerial.control import locked_kernel
    rng = np.random.default_rng(11)
    parameters = random_arm(rng, 2)
    config = ControllerConfig(acceleration_limit=limit)
    constants = locked_constants(config, parameters, parameters.total_mass, 0.05)
    for trial in range(300):
        p_d = rng.standard_normal((5, 3)) * rng.choice([1e-3, 1.0, 30.0])
        R0l_d = np.stack([random_rotation(rng), rng.standard_normal((3, 3))])
        integral = rng.standard_normal(3) * rng.choice([0.0, 0.01, 1.0])
        integral[trial % 3] = 0.0
        args = (constants, rng.standard_normal(3), rng.standard_normal(3), p_d, R0l_d,
                random_rotation(rng), rng.standard_normal(3), integral)
        F_d, margin, z_dot = locked_kernel.locked_force(*args)
        expected = _locked_force_by_whole_series(*args)
        assert F_d.tobytes() == expected[0].tobytes()
        assert margin == expected[1] and z_dot.tobytes() == expected[2].tobytes()
