"""Model files of the real kind (tests/real_files.py: the base frame off its COM, bodies
welded to the base and to links, rotors and passive links on movable joints off the arm,
damping, 4-decimal angles, .dae collision meshes, joint 1's axis 0 to 10 cm from the
base COM; URDF and xacro) load, and the controller's lumped model in its base frame C is
the file's: the composite of every arm body's group against Drake's
MultibodyPlant.CalcSpatialInertia on the file, the end-effector pose of the kernels and
of the generated plant against the file's plant, the kinetic energy against a closed
form of the base COM's move, `plan`'s end effector (MultibodyPlant's forward kinematics
of the file at the plan's rows) against the flat output; every new field's bad value is
one line."""

import math

import numpy as np
import pytest
from pydrake.geometry import Role
from pydrake.common.eigen_geometry import Quaternion
from pydrake.math import RigidTransform
from pydrake.multibody.math import SpatialVelocity
from pydrake.multibody.parsing import Parser
from pydrake.multibody.plant import AddMultibodyPlant, MultibodyPlant, MultibodyPlantConfig
from pydrake.systems.framework import DiagramBuilder

from geometry_files import random_state
from real_files import (
    file_state, kernel_end_effector, random_real_file, to_urdf, to_xacro, write_meshes,
    write_package)
from drake_aerial.model.layouts import positions_layout, velocities_layout
from drake_aerial.model.model_file import ModelFile, load_model_file
from drake_aerial.model.plant import check_layout, make_plant, ModelNames
from drake_aerial.validation import BadInputError
from drake_aerial.scenario import load_scenario, resolve

#: Relative to each quantity's largest entry. The controller's numbers are read to 15
#: significant digits (model/chain.py); Drake's composite sums the members' inertias
#: about the world's origin before shifting them to the arm body's, so the base is put
#: within 0.1 m of it (``_state``): shifts of m |p|^2 up to ~10 times the central
#: inertias (1e-4 to 3e-2 kg m^2), a few 1e-15 relative (measured: up to 2e-14 for the
#: central inertias, 5e-15 for the rest); 1e-12 still fails a 1 um error in a COM.
TOLERANCE = 1e-12
SEEDS = range(8)


def _close(actual, expected, what, tolerance=TOLERANCE):
    actual, expected = np.asarray(actual, float), np.asarray(expected, float)
    scale = float(np.max(np.abs(expected))) or 1.0
    error = float(np.max(np.abs(actual - expected)))
    assert error <= tolerance * scale, f"{what}: off by {error:.3g} (scale {scale:.3g})"


def _write(tmp_path, real):
    write_meshes(tmp_path / "meshes")
    path = tmp_path / "uav.urdf"
    path.write_text(to_urdf(real, "meshes"))
    return path


def _state(rng, n):
    """A random state whose base is within 0.1 m of the world's origin (TOLERANCE)."""
    q, v = random_state(rng, n)
    q[4:7] *= 0.1
    return q, v


def _spec(path, real, **fields):
    return ModelFile(file=str(path), base_body=real.base_body,
                     end_effector_frame=real.end_effector_frame, z1_perp=real.z1_perp,
                     **fields)


def _load(tmp_path, seed, **fields):
    real = random_real_file(seed)
    return real, load_model_file(_spec(_write(tmp_path, real), real, **fields))


def _composite(plant, context, names, about: str):
    """(mass, COM, central inertia) in the world of the bodies named: Drake's composite
    about the origin of body ``about``, re-expressed in the world."""
    frame = plant.GetBodyByName(about).body_frame()
    M = plant.CalcSpatialInertia(context, frame,
                                 [plant.GetBodyByName(name).index() for name in names])
    X_WF = frame.CalcPoseInWorld(context)
    R = X_WF.rotation().matrix()
    com = M.get_com()
    inertia = M.Shift(com).CalcRotationalInertia().CopyToFullMatrix3()
    return M.get_mass(), X_WF.multiply(com), R @ inertia @ R.T


@pytest.mark.parametrize("seed", SEEDS)
def test_what_the_loading_changed(tmp_path, seed):
    """Welded joints, lumped bodies, damping, collisions left out and joint 1's offset, as
    the generator wrote them."""
    real, loaded = _load(tmp_path, seed)
    assert loaded.names.joints == tuple(real.chain)
    assert loaded.welded_joints == tuple(real.welded)
    assert {(lump.body, lump.into) for lump in loaded.lumped} == real.lumped()
    for lump in loaded.lumped:
        assert lump.mass == real.bodies[lump.body].mass
    assert dict(loaded.damping) == real.damping
    assert loaded.left_out_collisions == real.collisions
    assert loaded.unusable_collisions == real.dae_collisions
    assert loaded.unusable_meshes == (".dae",)
    mass, com = real.base_com()
    _close(loaded.joint1_offset, real.joint1_offset, "joint 1's offset", 1e-12 / 0.1)
    assert loaded.gravity_moment == pytest.approx(mass * 9.81 * real.joint1_offset,
                                                  rel=1e-11, abs=1e-14)
    d = com - np.asarray(loaded.p_BC)   # C on joint 1's axis, nearest the base COM
    _close(np.linalg.norm(d), real.joint1_offset, "|p_BCcom|", 1e-12 / 0.1)
    assert abs(d @ real.z1) <= 1e-15
    if real.joint1_offset == 0.0:
        assert loaded.p_BC == tuple(com) or np.max(np.abs(d)) <= 1e-15
    notes = loaded.notes(contact=False)
    assert notes[0].startswith(f"lumped {len(real.lumped())} bodies")
    assert notes[1].startswith(f"welded {len(real.welded)} joints off the arm")
    assert f"left out {real.collisions} collision geometries (no contact" in notes[2]
    assert any(f"left out {real.dae_collisions} collision geometries (meshes .dae"
               in note for note in loaded.notes(contact=True))


def _published(path) -> MultibodyPlant:
    """The file as published: every body and joint of it (rotors spinning, the finger
    sliding), no geometry, finalized."""
    plant = MultibodyPlant(0.0)
    Parser(plant).AddModels(str(path))
    plant.Finalize()
    return plant


def _set_published(plant, context, real, q, v) -> list[int]:
    """Sets the published plant to the run's state (q, v) (every joint off the arm at
    rest at 0, where the loading welds it); returns the indices of the run's velocities
    in the published plant's."""
    n = real.n
    P, V = positions_layout(n), velocities_layout(n)
    base = plant.GetBodyByName(real.base_body)
    wxyz = P.block(q, "quaternion_WB")
    plant.SetFreeBodyPose(context, base, RigidTransform(
        Quaternion(wxyz / np.linalg.norm(wxyz)), P.block(q, "p_WB")))
    plant.SetFreeBodySpatialVelocity(context, base, SpatialVelocity(
        V.block(v, "w_WB_W"), V.block(v, "v_WB_W")))
    joints = [plant.GetJointByName(name) for name in real.chain]
    for joint, angle, rate in zip(joints, P.block(q, "r"), V.block(v, "rdot")):
        joint.set_angle(context, angle)
        joint.set_angular_rate(context, rate)
    start = base.floating_velocities_start_in_v()
    return list(range(start, start + 6)) + [joint.velocity_start() for joint in joints]


@pytest.mark.parametrize("seed", SEEDS)
def test_the_lumped_model_is_the_files_composite(tmp_path, seed):
    """At random states: each link's mass, COM and inertia in the generated plant of the
    controller's parameters against Drake's composite of its group on the file as
    published; the base's mass and central inertia, its COM moved onto joint 1's axis by
    exactly p_BCcom; the totals; the end-effector pose of the kernels, of the generated
    plant and of the run's plant against the file's (X_WB = X_WC X_CB); the kinetic
    energy against the closed form of the base COM's move, 1/2 m_b (|v_C + w x R d|^2 -
    |v_C|^2). The run's plant has one body per arm body (its welded bodies merged) and
    is the file's with the joints off the arm locked at 0: its mass matrix, bias and
    gravity terms are the file's on the arm's coordinates."""
    real, loaded = _load(tmp_path, seed)
    parameters = loaded.parameters
    n = parameters.n
    plant = _published(tmp_path / "uav.urdf")
    run = MultibodyPlant(0.0)
    loaded.add_to(run)
    run.Finalize()
    assert run.num_bodies() == len(['world', 'base']) + parameters.n  # and the links
    generated = make_plant(parameters)
    names = ModelNames.generated(n)
    m_b, com_B = real.base_com()
    d_B = com_B - np.asarray(loaded.p_BC)
    everything = [b.name for b in real.bodies.values()]
    rng = np.random.default_rng(seed)
    for _ in range(3):
        q_C, v_C = _state(rng, n)
        q, v, R = file_state(loaded, q_C, v_C)
        context, gen_context = plant.CreateDefaultContext(), generated.CreateDefaultContext()
        run_context = run.CreateDefaultContext()
        arm = _set_published(plant, context, real, q, v)
        run.SetPositions(run_context, q)
        run.SetVelocities(run_context, v)
        generated.SetPositions(gen_context, q_C)
        generated.SetVelocities(gen_context, v_C)
        for body, gen_name in zip([real.base_body] + [f"link_{i}" for i in range(1, n + 1)],
                                  [names.base_body, *names.links]):
            group = [b.name for b in real.bodies.values() if b.into == body and b.mass > 0]
            mass, com, inertia = _composite(plant, context, group, body)
            gen_mass, gen_com, gen_inertia = _composite(generated, gen_context, [gen_name],
                                                        gen_name)
            _close(gen_mass, mass, f"{body}: mass")
            _close(gen_inertia, inertia, f"{body}: central inertia")
            moved = R @ d_B if body == real.base_body else 0.0
            _close(gen_com + moved, com, f"{body}: COM")
        mass, com, _ = _composite(plant, context, everything, real.base_body)
        gen_mass, gen_com, _ = _composite(generated, gen_context,
                                          [names.base_body, *names.links], names.base_body)
        _close(gen_mass, mass, "total mass")
        _close(gen_com + m_b / mass * (R @ d_B), com, "total COM")
        X = plant.GetFrameByName(real.end_effector_frame).CalcPoseInWorld(context)
        R_t, p_t = kernel_end_effector(parameters, q_C)
        X_gen = generated.GetFrameByName(names.end_effector_frame).CalcPoseInWorld(
            gen_context)
        X_run = run.GetFrameByName(real.end_effector_frame).CalcPoseInWorld(run_context)
        for what, (rotation, position) in {
                "kernels": (R_t, p_t),
                "generated plant": (X_gen.rotation().matrix(), X_gen.translation()),
                "run's plant": (X_run.rotation().matrix(), X_run.translation())}.items():
            _close(rotation, X.rotation().matrix(), f"end-effector attitude ({what})")
            _close(position, X.translation(), f"end-effector position ({what})")
        w, v_WC = v_C[:3], v_C[3:6]
        moved = 0.5 * m_b * (np.sum((v_WC + np.cross(w, R @ d_B)) ** 2) - v_WC @ v_WC)
        _close(generated.CalcKineticEnergy(gen_context) + moved,
               plant.CalcKineticEnergy(context), "kinetic energy")
        _close(run.CalcMassMatrix(run_context),
               plant.CalcMassMatrix(context)[np.ix_(arm, arm)], "run's plant: mass matrix")
        _close(run.CalcBiasTerm(run_context), plant.CalcBiasTerm(context)[arm],
               "run's plant: bias term")
        _close(run.CalcGravityGeneralizedForces(run_context),
               plant.CalcGravityGeneralizedForces(context)[arm], "run's plant: gravity")


#: `plan`'s end effector against the flat output. The plan's numerical path from the flat
#: output (R_t, p_t) to a row (q_WB, p_WB, r) and back through MultibodyPlant's forward
#: kinematics of the file: R1 = R_t (Q_n R_LE)^T and p_WC = p_t - R1 p_ee (eqs. (12)-(13)),
#: r1 = r1a - phi, R_WB = R1 exp(-r1 z1^), p_WB = p_WC - R_WB p_BC, the quaternion, then
#: Drake's pose composition along the file's joints: a few tens of 3 x 3 products and
#: rotations about axes by angles |r| < 7 rad (a whole turn of r1a's branch), each off by
#: a few eps relative, on positions of at most 2.5 m (the robot's own screws here) and
#: lever arms below 0.5 m: ~1e-14 m and rad. The controller's parameters are the file's
#: to 15 significant digits (5e-16 relative of lengths below 0.5 m), and z1_perp, made
#: perpendicular to the 4-decimal z1, only chooses the base attitude, whose joints the
#: row gives with it. 1e-12 leaves a factor 100 and is 1000 times tighter than the 1e-9
#: the documented bound (measured: up to 1.1e-15 m and 2.3e-15 in R's entries).
PLAN_TOLERANCE = 1e-12
#: The robot's own screw is refused for seed 2 (no attitude axis keeps Lemma 1's tilt
#: margin with its tool frame; `default_trajectory` names the cause), so it is left out.
PLAN_SEEDS = (0, 1, 3, 4, 5, 6, 7)


@pytest.mark.parametrize("seed", PLAN_SEEDS)
def test_the_plans_end_effector_is_on_the_flat_output(tmp_path, seed):
    """`plan` on a file of the real kind with the robot's own defaults (its screw and its
    start on the reference): at every row, the end-effector frame of MultibodyPlant's
    forward kinematics of the file as published (its base link at the row's q_WB, p_WB,
    its chain joints at r, every other joint at 0: where the loading welds them) is the
    flat output's pose at the row's time."""
    from pydrake.math import RotationMatrix
    from drake_aerial.experiments.plan_outputs import scenario_plan
    from drake_aerial.planning.trajectories import evaluate_flat_output
    from drake_aerial.scenario import load_scenario, resolve
    real = random_real_file(seed)
    path = _write(tmp_path, real)
    (tmp_path / "s.yaml").write_text(
        f"s: {{model_file: {{file: {path.name}, base_body: {real.base_body}, "
        f"end_effector_frame: {real.end_effector_frame}, z1_perp: "
        f"{[float(x) for x in real.z1_perp]}}}, duration: 4.5}}\n")  # a period of the screw
    scenario = load_scenario(filename=str(tmp_path / "s.yaml"), scenario_name="s")
    plan = scenario_plan(scenario)
    pose, references = resolve(scenario).flat_output
    assert any(note.startswith("no trajectory given") for note in plan.notes)
    plant = MultibodyPlant(0.0)
    Parser(plant).AddModels(str(path))
    plant.Finalize()
    context = plant.CreateDefaultContext()
    base = plant.GetBodyByName(real.base_body)
    joints = [plant.GetJointByName(name) for name in real.chain]
    frame = plant.GetFrameByName(real.end_effector_frame)
    quaternions, positions, angles = (plan.block("q_WB_"), plan.block("p_WB_"),
                                      plan.block("r_"))
    assert quaternions.shape[1] == 4 and angles.shape[1] == real.n
    worst = np.zeros(2)
    for t, quaternion, p_WB, r in zip(plan.column("t"), quaternions, positions, angles):
        plant.SetFreeBodyPose(context, base, RigidTransform(
            RotationMatrix(Quaternion(quaternion)), p_WB))
        for joint, angle in zip(joints, r):
            joint.set_angle(context, angle)
        X_WE = frame.CalcPoseInWorld(context)
        flat = evaluate_flat_output(pose, references, float(t))
        worst = np.maximum(worst, [np.max(np.abs(X_WE.translation() - flat.p_t.value)),
                                   np.max(np.abs(X_WE.rotation().matrix() - flat.R_t.value))])
    assert plan.data.shape[0] == 451 and np.max(np.abs(positions)) < 2.5
    assert np.all(worst <= PLAN_TOLERANCE), worst


def _proximity(loaded, contact: bool):
    builder = DiagramBuilder()
    plant, scene_graph = AddMultibodyPlant(MultibodyPlantConfig(time_step=0.0), builder)
    loaded.add_to(plant, contact=contact)
    plant.Finalize()
    check_layout(plant, loaded.parameters.n, loaded.names)
    inspector = scene_graph.model_inspector()
    return plant, inspector.NumGeometriesWithRole(Role.kProximity)


@pytest.mark.parametrize("seed", [0, 1])
def test_the_plant_has_the_chain_joints_only(tmp_path, seed):
    """7 + n positions (every joint off the arm welded); no collision geometry without
    contact, the file's but its .dae meshes with it."""
    real, loaded = _load(tmp_path, seed)
    for contact, expected in ((False, 0), (True, real.collisions - real.dae_collisions)):
        plant, count = _proximity(loaded, contact)
        assert plant.num_positions() == 7 + real.n and plant.num_velocities() == 6 + real.n
        assert count == expected
        for joint, b in real.damping.items():   # the damping is the plant's
            assert plant.GetJointByName(joint).default_damping() == b


def _package_tree(tmp_path, real):
    package = write_package(tmp_path / "src" / "my_uav_description")
    (package / "urdf").mkdir()
    (package / "urdf" / "uav.urdf.xacro").write_text(to_xacro(real))
    (package / "urdf" / "uav.urdf").write_text(to_urdf(real, "../meshes"))
    return package


def _same_model(a, b):
    assert a.parameters == b.parameters
    for name in ("p_BC", "joint1_offset", "lumped", "welded_joints", "damping",
                 "left_out_collisions", "unusable_collisions"):
        assert getattr(a, name) == getattr(b, name), name


@pytest.mark.parametrize("seed", [1, 2])
def test_xacro_reads_as_its_urdf(tmp_path, seed):
    """A .urdf.xacro in its package ($(find) through the package.xml above it, a macro,
    an argument) reads as the URDF written from the same numbers, bit for bit; from
    outside the package through package_paths; the argument changes the plate's mass."""
    real = random_real_file(seed)
    package = _package_tree(tmp_path, real)
    urdf = load_model_file(_spec(package / "urdf" / "uav.urdf", real))
    _same_model(load_model_file(_spec(package / "urdf" / "uav.urdf.xacro", real)), urdf)
    outside = tmp_path / "robots" / "uav.urdf.xacro"
    outside.parent.mkdir()
    outside.write_text(to_xacro(real))
    _same_model(load_model_file(_spec(outside, real, package_paths=["../src"])), urdf)
    _same_model(load_model_file(_spec(outside, real, package_paths=[str(package)])), urdf)
    heavier = load_model_file(_spec(outside, real, package_paths=["../src"],
                                    xacro_args={"plate_mass": "0.3"}))
    (plate,) = [lump for lump in heavier.lumped if lump.body == "mount_plate"]
    assert plate.mass == 0.3
    link = int(plate.into.split("_")[1]) - 1
    assert heavier.parameters.links[link].mass == pytest.approx(
        urdf.parameters.links[link].mass + 0.02, rel=1e-15)


def test_package_urls_through_package_paths(tmp_path):
    """package:// meshes of a package found through package_paths (a folder of
    packages)."""
    real = random_real_file(3)
    package = _package_tree(tmp_path, real)
    path = tmp_path / "robots" / "uav.urdf"
    path.parent.mkdir()
    path.write_text(to_urdf(real, "package://my_uav_description/meshes"))
    loaded = load_model_file(_spec(path, real, package_paths=["../src"]))
    _same_model(loaded, load_model_file(_spec(package / "urdf" / "uav.urdf", real)))
    with pytest.raises(BadInputError, match="my_uav_description"):
        load_model_file(_spec(path, real))


def _one_line(spec, expected, *, contents=None):
    with pytest.raises(BadInputError) as info:
        load_model_file(spec)
    message = str(info.value)
    assert "\n" not in message and expected in message, message
    if contents is not None:
        assert contents not in message, message
    return message


XACRO_ERRORS = {
    "unknown_package": ("$(find my_uav_description)", "$(find no_such_pkg)",
                        "uav.urdf.xacro: $(find no_such_pkg): no package 'no_such_pkg'"),
    "undefined_property": ('value="$(find my_uav_description)/meshes"',
                           'value="${undefined_thing}/meshes"', "uav.urdf.xacro: xacro: "),
    "malformed": ("</robot>", "<robot>", "uav.urdf.xacro: xacro: "),
    "undefined_argument": ('$(arg plate_mass)', '$(arg no_such_arg)',
                           "uav.urdf.xacro: xacro: Undefined substitution argument"),
}


@pytest.mark.parametrize("case", sorted(XACRO_ERRORS))
def test_xacro_errors_are_one_line(tmp_path, case):
    old, new, expected = XACRO_ERRORS[case]
    real = random_real_file(0)
    package = _package_tree(tmp_path, real)
    path = package / "urdf" / "uav.urdf.xacro"
    text = path.read_text()
    assert old in text
    path.write_text(text.replace(old, new))
    _one_line(_spec(path, real), expected, contents="<link")


BAD_FIELDS = {
    "package_paths_not_a_folder": ({"package_paths": ["no_such_folder"]},
                                   "model_file.package_paths: 'no_such_folder' is not a folder"),
    "package_paths_not_a_list": ({"package_paths": "meshes"},
                                 "model_file.package_paths='meshes' must be a list"),
    "xacro_args_not_strings": ({"xacro_args": {"plate_mass": 0.3}},
                               "model_file.xacro_args must map argument names to strings"),
    "xacro_args_for_a_urdf": ({"xacro_args": {"plate_mass": "0.3"}},
                              "model_file.xacro_args given for uav.urdf, which is not a xacro"),
    "angle_tolerance_zero": ({"angle_tolerance": 0.0},
                             "model_file.angle_tolerance=0.0 must be in (0, 0.01] rad"),
    "angle_tolerance_nan": ({"angle_tolerance": math.nan},
                            "model_file.angle_tolerance=nan must be in (0, 0.01] rad"),
    "angle_tolerance_too_tight": ({"angle_tolerance": 1e-6},
                                  "is not perpendicular to z1 = "),
    "max_joint1_offset_negative": ({"max_joint1_offset": -0.1},
                                   "model_file.max_joint1_offset=-0.1 must be a finite"),
    "max_joint1_offset_exceeded": ({"max_joint1_offset": 0.03},
                                   "from the base COM, beyond model_file.max_joint1_offset = "
                                   "0.03 m"),
}


@pytest.mark.parametrize("case", sorted(BAD_FIELDS))
def test_bad_new_fields_are_one_line(tmp_path, case):
    fields, expected = BAD_FIELDS[case]
    real = random_real_file(1)   # joint 1's axis 3.5 to 10 cm from the base COM
    assert real.joint1_offset > 0.035
    message = _one_line(_spec(_write(tmp_path, real), real, **fields), expected)
    if case == "max_joint1_offset_exceeded":
        assert f"passes {real.joint1_offset:.6g} m" in message
    if case == "angle_tolerance_too_tight":
        assert "> model_file.angle_tolerance = 1e-06" in message


def test_z1_perp_made_exactly_perpendicular(tmp_path):
    """A 4-decimal joint 1 frame turns z1 by ~4e-6 rad from the z1_perp written against
    the exact angles: within angle_tolerance, then Gram-Schmidt (unit, perpendicular)."""
    real, loaded = _load(tmp_path, 2)
    z1_perp, z1 = np.asarray(loaded.parameters.z1_perp), loaded.parameters.z1
    assert 1e-7 < abs(np.asarray(real.z1_perp) @ real.z1) < 1e-4
    assert abs(z1_perp @ z1) <= 1e-16 and abs(np.linalg.norm(z1_perp) - 1.0) <= 1e-16
    assert np.linalg.norm(z1_perp - real.z1_perp) < 1e-4


def test_z1_perp_within_rounding_taken_as_given():
    """A file whose angles are exact (the shipped inspector: z1 from Drake's rotations,
    ~1e-15 off perpendicular to the given z1_perp) keeps z1_perp as written, so it flies
    as it did before the correction existed."""
    from drake_aerial.model.chain import EXACT_ORTHOGONALITY
    parameters = resolve(load_scenario(scenario_name="inspector")).parameters
    assert list(parameters.z1_perp) == [0.0, 0.0, 1.0]
    assert 0.0 < abs(np.asarray(parameters.z1_perp) @ parameters.z1) <= EXACT_ORTHOGONALITY


def test_sdformat_rotor_welded_and_lumped(tmp_path):
    """SDFormat: a rotor link on a continuous joint off the arm (a .dae collision mesh,
    a relative .dae visual) is welded, lumped into the base, its collision left out; the
    plant has 7 + n positions and the end-effector pose is the file's (through C)."""
    from drake_aerial.model import sdf
    from drake_aerial.model.parameters import three_joint_parameters
    write_meshes(tmp_path / "meshes")
    rotor = ('<link name="rotor"><pose relative_to="base">0.2 0.1 0.05 0 0 0.7854</pose>'
             '<inertial><mass>0.02</mass><inertia><ixx>1e-5</ixx><iyy>1e-5</iyy><izz>2e-5'
             '</izz></inertia></inertial><collision name="c"><geometry><mesh><uri>meshes/'
             'rotor.dae</uri></mesh></geometry></collision><visual name="v"><geometry><mesh>'
             '<uri>meshes/rotor.dae</uri></mesh></geometry></visual></link><joint '
             'name="rotor_joint" type="continuous"><parent>base</parent><child>rotor</child>'
             '<axis><xyz>0 0 1</xyz></axis></joint>\n  </model>')
    text = sdf.to_sdf(three_joint_parameters())
    path = tmp_path / "arm.sdf"
    path.write_text(text.replace("</model>", rotor))
    loaded = load_model_file(ModelFile(file=str(path), base_body=sdf.BASE_BODY,
                                       end_effector_frame=sdf.END_EFFECTOR_FRAME))
    assert loaded.welded_joints == ("rotor_joint",)
    assert [tuple(lump) for lump in loaded.lumped] == [("rotor", "base", 0.02)]
    assert (loaded.left_out_collisions, loaded.unusable_collisions) == (1, 1)
    # The base COM moves by 0.02 (0.2, 0.1, 0.05) / 1.52 m: 0.02 sqrt(0.2^2 + 0.05^2) /
    # 1.52 from joint 1's axis (y, through the base frame's origin).
    assert loaded.joint1_offset == pytest.approx(0.02 * math.hypot(0.2, 0.05) / 1.52,
                                                 rel=1e-14)
    plant, count = _proximity(loaded, contact=True)
    assert plant.num_positions() == 7 + 3 and count == 0
    parameters = loaded.parameters
    context = plant.CreateDefaultContext()
    for q_C, v_C in [random_state(np.random.default_rng(k), 3) for k in range(3)]:
        q, _, _ = file_state(loaded, q_C, v_C)
        plant.SetPositions(context, q)
        X = plant.GetFrameByName(sdf.END_EFFECTOR_FRAME).CalcPoseInWorld(context)
        R_t, p_t = kernel_end_effector(parameters, q_C)
        _close(R_t, X.rotation().matrix(), "end-effector attitude")
        _close(p_t, X.translation(), "end-effector position")


@pytest.mark.parametrize("fields, expected", [
    ("angle_tolerance: 0.0", "model_file.angle_tolerance=0.0 must be in (0, 0.01] rad"),
    ("max_joint1_offset: 0.03", "beyond model_file.max_joint1_offset = 0.03 m"),
    ("xacro_args: {plate_mass: '0.3'}", "model_file.xacro_args given for uav.urdf"),
    ("package_paths: [nowhere]", "model_file.package_paths: 'nowhere' is not a folder"),
])
def test_bad_new_fields_from_a_scenario_exit_2(tmp_path, capsys, fields, expected):
    from helpers import assert_bad_input
    from drake_aerial.cli import main
    real = random_real_file(1)
    _write(tmp_path, real)
    scenarios = tmp_path / "scenarios.yaml"
    scenarios.write_text(f"s: {{model_file: {{file: uav.urdf, base_body: {real.base_body}, "
                         f"end_effector_frame: {real.end_effector_frame}, {fields}}}}}\n")
    out = tmp_path / "out"
    assert_bad_input(capsys, main, ["simulate", "--scenario_file", str(scenarios),
                                    "--scenario_name", "s", "--out", str(out)], expected, out)


def test_a_rewritten_file_keeps_line_breaks_in_its_names():
    """The prepared and merged texts parse back to the same names: a line break, a
    carriage return and a tab in an attribute's value are written as references."""
    from drake_aerial.model.prepare import parse_xml, to_xml
    name = "joint2\nsecond\rthird\tfourth"
    document = parse_xml('<robot name="r"><joint name="joint2&#10;second&#13;third&#9;'
                         'fourth" type="fixed"/><link name="a&amp;b &#xE000;"/></robot>')
    again = parse_xml(to_xml(document))
    assert again.getElementsByTagName("joint")[0].getAttribute("name") == name
    assert again.getElementsByTagName("link")[0].getAttribute("name") == "a&b \ue000"
