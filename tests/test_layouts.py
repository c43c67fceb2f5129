"""The packed-vector layouts: the compiled kernels' offsets (module constants) and
helpers against the one `Layout` of each vector, for n = 1..6, on random contents; the
readers and writers of each port against its layout; the Layout class's own checks.

A shifted offset anywhere (a constant, a compiled helper's arithmetic, a block of a
layout) makes one of these fail."""

import numpy as np
import pytest

from drake_aerial.control import layouts as control
from drake_aerial.math.layout import Layout
from drake_aerial.model import layouts as model
from drake_aerial.model.plant import StateLayout
from drake_aerial.planning import layouts as planning
from drake_aerial.quadrotor.layouts import reference_layout
from drake_aerial.quadrotor.systems import pack_reference, unpack_reference

JOINTS = range(1, 7)


def _random_blocks(rng, layout):
    return {name: rng.normal(size=shape) for name, shape in layout.blocks}


# ----- the module constants are the layouts' offsets ---------------------------------
def _constants():
    """(constant, its value, the layout function, the block) for every exported offset."""
    m, c = model, control
    return [
        ("QUATERNION", m.QUATERNION, m.positions_layout, "quaternion_WB"),
        ("BASE_POSITION", m.BASE_POSITION, m.positions_layout, "p_WB"),
        ("JOINT_POSITIONS", m.JOINT_POSITIONS, m.positions_layout, "r"),
        ("ANGULAR_VELOCITY", m.ANGULAR_VELOCITY, m.velocities_layout, "w_WB_W"),
        ("LINEAR_VELOCITY", m.LINEAR_VELOCITY, m.velocities_layout, "v_WB_W"),
        ("JOINT_RATES", m.JOINT_RATES, m.velocities_layout, "rdot"),
        ("SHAPE_JOINTS", m.SHAPE_JOINTS, m.shape_velocity_layout, "rdot"),
        ("COMMAND_F0_Z1", m.COMMAND_F0_Z1, m.command_layout, "F0_z1"),
        ("COMMAND_F0_Z1PERP", m.COMMAND_F0_Z1PERP, m.command_layout, "F0_z1perp"),
        ("COMMAND_TAU0", m.COMMAND_TAU0, m.command_layout, "tau0"),
        ("COMMAND_TAU_R", m.COMMAND_TAU_R, m.command_layout, "tau_r"),
        ("GEOMETRY_TOTAL_MASS", m.GEOMETRY_TOTAL_MASS, m.geometry_layout, "total_mass"),
        ("GEOMETRY_Z1", m.GEOMETRY_Z1, m.geometry_layout, "z1"),
        ("GEOMETRY_X", m.GEOMETRY_X, m.geometry_layout, "x"),
        ("GEOMETRY_Y", m.GEOMETRY_Y, m.geometry_layout, "y"),
        ("GEOMETRY_MARGIN", m.GEOMETRY_MARGIN, m.geometry_layout, "margin_min"),
        ("GEOMETRY_LINKS", m.GEOMETRY_LINKS, m.geometry_layout, "axes"),
        ("MEMORY_Q_REFERENCE", c.MEMORY_Q_REFERENCE, c.shape_memory_layout, "q_reference"),
        ("MEMORY_PHI_BRANCH", c.MEMORY_PHI_BRANCH, c.shape_memory_layout, "phi_branch"),
        ("MEMORY_JOINT_INTEGRAL", c.MEMORY_JOINT_INTEGRAL, c.shape_memory_layout,
         "joint_integral"),
        ("DIAGNOSTICS_XI_E", c.DIAGNOSTICS_XI_E, c.shape_diagnostics_layout, "xi_e"),
        ("DIAGNOSTICS_BRANCH", c.DIAGNOSTICS_BRANCH, c.shape_diagnostics_layout, "branch"),
        ("DIAGNOSTICS_MARGIN_FORCE", c.DIAGNOSTICS_MARGIN_FORCE, c.shape_diagnostics_layout,
         "margin_force"),
        ("DIAGNOSTICS_OMEGA_E_NORM", c.DIAGNOSTICS_OMEGA_E_NORM, c.shape_diagnostics_layout,
         "omega_e_norm"),
        ("DIAGNOSTICS_R_F", c.DIAGNOSTICS_R_F, c.shape_diagnostics_layout, "r_f"),
        ("ESTIMATE_F_HAT", c.ESTIMATE_F_HAT, c.estimate_layout, "f_hat_W"),
        ("ESTIMATE_TAU_HAT", c.ESTIMATE_TAU_HAT, c.estimate_layout, "tau_hat"),
    ] + [(f"{name}.{block}", offset, layout, block)
         for name, offsets, layout in _offset_tuples()
         for block, offset in zip(offsets._fields, offsets)]


def _offset_tuples():
    """(name, the named tuple of offsets, its layout function) of each constant array:
    every block the tuple has, derived from the tuple itself."""
    c = control
    return [("LOCKED", c.LOCKED, lambda n: c.LOCKED_CONSTANTS),
            ("SHAPE", c.SHAPE, c.shape_constants_layout),
            ("OBSERVER", c.OBSERVER, c.observer_constants_layout)]


@pytest.mark.parametrize("name, offsets, layout", _offset_tuples(),
                         ids=[name for name, _, _ in _offset_tuples()])
def test_the_offset_tuples_cover_every_fixed_block(name, offsets, layout):
    """Each tuple holds its layout's blocks in order, up to the first whose offset moves
    with n (every block, for a layout of fixed size): no block the kernels could read at
    a fixed offset is left out."""
    names = list(layout(0).names)
    count = len(offsets._fields)
    assert list(offsets._fields) == names[:count], name
    if count < len(names):
        assert len({layout(n).offset(names[count]) for n in JOINTS}) > 1, name


@pytest.mark.parametrize("constant", _constants(), ids=lambda constant: constant[0])
def test_every_kernel_offset_is_its_layouts(constant):
    _, value, layout, name = constant
    assert [value] * len(JOINTS) == [layout(n).offset(name) for n in JOINTS]


@pytest.mark.parametrize("n", JOINTS)
def test_y2_offsets_are_the_derivative_layouts(n):
    layout = planning.y2_layout(n)
    for name, column in (("p", planning.Y2_P), ("R0l", planning.Y2_R0L),
                         ("r_f", planning.Y2_R_F)):
        assert layout.slice(name).start == layout.count * column
        assert layout.column(name) == column


# ----- the compiled helpers against the layouts ---------------------------------------
@pytest.mark.parametrize("n", JOINTS)
def test_compiled_model_helpers_match_the_layouts(n):
    rng = np.random.default_rng(n)
    state = model.state_layout(n)
    x = rng.normal(size=state.size)
    q, v, joints = model.split_state(x)
    assert joints == n == model.joint_count(state.size)
    np.testing.assert_array_equal(q, state.block(x, "q"))
    np.testing.assert_array_equal(v, state.block(x, "v"))
    assert model.velocities_size(n) == model.velocities_layout(n).size
    assert model.shape_size(n) == model.shape_velocity_layout(n).size
    assert model.command_size(n) == model.command_layout(n).size
    geometry = model.geometry_layout(n)
    blocks = _random_blocks(rng, geometry)
    unpacked = model.unpack_geometry(geometry.pack(**blocks), n)
    for name, value in zip(("axes", "offsets", "coms", "masses", "R_LE", "total_mass", "z1",
                            "x", "y", "margin_min"), unpacked):
        np.testing.assert_array_equal(value, blocks[name], err_msg=name)
    assert model.geometry_links(n) == (*(geometry.offset(name) for name in (
        "axes", "offsets", "coms", "masses")), geometry.size)


@pytest.mark.parametrize("n", JOINTS)
def test_compiled_control_helpers_match_the_layouts(n):
    rng = np.random.default_rng(10 + n)
    constants = control.shape_constants_layout(n)
    blocks = _random_blocks(rng, constants)
    for name, value in zip(("k_gamma", "k_mu", "k_i_r"),
                           control.shape_gains(constants.pack(**blocks), n)):
        np.testing.assert_array_equal(value, blocks[name], err_msg=name)
    diagnostics = control.shape_diagnostics_layout(n)
    blocks = _random_blocks(rng, diagnostics)
    np.testing.assert_array_equal(
        control.pack_shape_diagnostics(*(blocks[name] for name in diagnostics.names)),
        diagnostics.pack(**blocks))
    assert control.shape_diagnostics_size(n) == diagnostics.size
    assert control.estimate_size(n) == control.estimate_layout(n).size
    memory = control.observer_memory_layout(n)
    assert control.observer_memory_offsets(n) == (
        memory.offset("v_com"), memory.offset("mu"), memory.offset("M"))
    assert memory.offset("known_com") == memory.offset("v_com") + 3
    assert memory.offset("known_shape") == memory.offset("mu") + model.shape_size(n)
    assert memory.offset("estimate") == 0 and memory.names[-1] == "started"


@pytest.mark.parametrize("n", JOINTS)
def test_compiled_y1_reader_matches_the_layout(n):
    rng = np.random.default_rng(10 + n)
    layout = planning.y1_layout(n)
    y1 = rng.normal(size=layout.size)
    for actual, (name, shape) in zip(planning.y1_blocks(y1, n), (
            ("R_WE", (3, 3)), ("p_WE", None), ("r_rest", None))):
        np.testing.assert_array_equal(actual, layout.block(y1, name, shape))


@pytest.mark.parametrize("n", JOINTS)
def test_compiled_y2_reader_and_writer_match_the_layout(n):
    rng = np.random.default_rng(20 + n)
    layout = planning.y2_layout(n)
    p, R0l, r_f = (rng.normal(size=(layout.count, size)) for size in layout.sizes)
    y2 = layout.pack(p, R0l, r_f)
    np.testing.assert_array_equal(planning.pack_y2(p, R0l, r_f), y2)
    for actual, expected in zip(planning.y2_blocks(y2, n), (p, R0l, r_f)):
        np.testing.assert_array_equal(actual, expected)


# ----- the Python readers and writers ------------------------------------------------
@pytest.mark.parametrize("n", JOINTS)
def test_the_quadrotor_reference_round_trips(n):
    rng = np.random.default_rng(30 + n)

    class Derivatives:
        def __init__(self, values):
            self.values = values

        def derivatives(self):
            return self.values

    layout = reference_layout(n)
    blocks = _random_blocks(rng, layout)
    sample = type("Sample", (), {})()
    for name in ("p_c", "R_WB", "r"):
        setattr(sample, name, Derivatives(blocks[name]))
    sample.w_WB_B, sample.w_dot_WB_B = blocks["w_WB_B"], blocks["w_dot_WB_B"]
    sample.residual = float(blocks["residual"])
    vector = pack_reference(sample)
    np.testing.assert_array_equal(vector, layout.pack(**blocks))
    for value, name in zip(unpack_reference(vector, n), layout.names):
        np.testing.assert_array_equal(value, blocks[name], err_msg=name)


@pytest.mark.parametrize("n", JOINTS)
def test_the_state_layout_reads_drakes_order(n):
    """The quaternion, base position and joints of q, and the rates of v, where
    MultibodyPlant puts them (check_layout asks the plant itself)."""
    layout = StateLayout(n)
    x = np.arange(layout.size, dtype=float)
    np.testing.assert_array_equal(layout.q(x), x[: layout.positions.size])
    np.testing.assert_array_equal(layout.v(x), x[layout.positions.size:])
    np.testing.assert_array_equal(layout.positions.block(layout.q(x), "r"),
                                  x[model.JOINT_POSITIONS: layout.positions.size])


# ----- the Layout class ---------------------------------------------------------------
def test_a_layout_packs_and_reads_back_its_blocks():
    layout = Layout.of(("a", ()), ("b", 3), ("c", (2, 2)))
    vector = layout.pack(a=1.0, b=[2, 3, 4], c=[[5, 6], [7, 8]])
    np.testing.assert_array_equal(vector, np.arange(1.0, 9.0))
    assert layout.size == 8 and layout.sizes == [1, 3, 4]
    assert layout.offset("c") == 4 and layout.slice("b") == slice(1, 4)
    np.testing.assert_array_equal(layout.block(vector, "c"), [[5, 6], [7, 8]])
    stack = np.stack([vector, 2 * vector])
    np.testing.assert_array_equal(layout.block(stack, "b"), [[2, 3, 4], [4, 6, 8]])
    assert layout.block(stack, "a").shape == (2,)


def test_a_layout_refuses_what_does_not_fit():
    layout = Layout.of(("a", ()), ("b", 3))
    with pytest.raises(ValueError, match="block 'b' takes 3 entries, got 2"):
        layout.pack(a=1.0, b=[1, 2])
    with pytest.raises(ValueError, match="blocks"):
        layout.pack(a=1.0)
    with pytest.raises(ValueError, match="5 entries for a layout of 4"):
        layout.block(np.zeros(5), "a")
    with pytest.raises(KeyError, match="no block 'c'"):
        layout.offset("c")
    with pytest.raises(ValueError, match="repeated"):
        Layout.of(("a", 1), ("a", 2))


def test_a_layout_packs_a_configs_fields_by_name_and_gives_its_offsets():
    import dataclasses

    @dataclasses.dataclass
    class Config:
        gain: list
        limit: float
        unused: float = 7.0

    layout = Layout.of(("limit", ()), ("gain", 3), ("mass", ()))
    vector = layout.pack_from(Config(gain=[1.0, 2.0, 3.0], limit=4.0), mass=5.0)
    np.testing.assert_array_equal(vector, [4.0, 1.0, 2.0, 3.0, 5.0])
    with pytest.raises(ValueError, match="given by Config and by name"):
        layout.pack_from(Config(gain=[1.0, 2.0, 3.0], limit=4.0), mass=5.0, limit=1.0)
    with pytest.raises(ValueError, match="blocks"):   # a block neither gives
        layout.pack_from(Config(gain=[1.0, 2.0, 3.0], limit=4.0))
    offsets = layout.offsets()
    assert offsets == (0, 1, 4) and (offsets.limit, offsets.gain, offsets.mass) == (0, 1, 4)
    assert layout.offsets(until="gain")._fields == ("limit", "gain")


# ----- no module but the layouts computes a size or an offset from n ---------------------
ROOT = __import__("pathlib").Path(__file__).resolve().parent.parent
LAYOUT_MODULES = {"drake_aerial/math/layout.py", "drake_aerial/model/layouts.py",
                  "drake_aerial/control/layouts.py", "drake_aerial/planning/layouts.py",
                  "drake_aerial/quadrotor/layouts.py"}
#: Arithmetic on n that is no packed vector's size or offset: the joint numbers 1..n,
#: random seeds per n, and the count of a scene's geometries (base, n links, 3 axes).
NOT_A_LAYOUT = ("range(1, n + 1)", "default_rng(", "NumGeometriesWithRole(")


def _arithmetic_on_n(path):
    """(line, text) of each `k + n`, `n + k`, `k * n`, `n * k` in the code of ``path``
    (strings and comments aside), k a number; n the name or an attribute."""
    import io
    import tokenize
    text = path.read_text()
    tokens = [t for t in tokenize.generate_tokens(io.StringIO(text).readline)
              if t.type not in (tokenize.NL, tokenize.NEWLINE, tokenize.COMMENT)]
    lines = text.splitlines()
    hits = []
    for i, token in enumerate(tokens):
        if token.type != tokenize.NAME or token.string != "n":
            continue
        before = tokens[i - 2: i] if i >= 2 else []
        after = tokens[i + 1: i + 3]
        numeric_before = (len(before) == 2 and before[0].type == tokenize.NUMBER
                          and before[1].string in "+*")
        numeric_after = (len(after) == 2 and after[0].string in ("+", "*")
                         and after[1].type == tokenize.NUMBER)
        line = lines[token.start[0] - 1]
        if (numeric_before or numeric_after) and not any(ok in line for ok in NOT_A_LAYOUT):
            hits.append((token.start[0], line.strip()))
    return hits


def test_no_size_or_offset_arithmetic_on_n_outside_the_layout_modules():
    found = []
    for path in sorted([*ROOT.glob("drake_aerial/**/*.py"), *ROOT.glob("tests/*.py")]):
        name = path.relative_to(ROOT).as_posix()
        if name not in LAYOUT_MODULES:
            found += [f"{name}:{line}: {text}" for line, text in _arithmetic_on_n(path)]
    assert not found, "\n".join(found)


def test_the_search_finds_arithmetic_on_n(tmp_path):
    """The search above can fail: it finds each form, in code only."""
    source = tmp_path / "example.py"
    source.write_text('a = x[: 7 + n]\nb = n + 5\nc = 2 * n\nd = p.n * 3\n'
                      'e = "6 + n"  # 5 + n\nf = range(1, n + 1)\n')
    assert [line for line, _ in _arithmetic_on_n(source)] == [1, 2, 3, 4]
