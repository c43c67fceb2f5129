"""Figures 4-9: files written atomically, in order, and containing the logged quantities."""

import numpy as np
import pytest
from matplotlib.colors import to_rgba

from drake_aerial.model.layouts import command_layout
from drake_aerial.simulation import figures
from drake_aerial.simulation.figures import (
    _fig_base_force, _fig_ee_attitude_error, _fig_ee_position, _fig_joints,
    _fig_rf_tracking, _fig_snapshots, write_figures)

NAMES = ["fig4_snapshots.png", "fig5_rf_tracking.png", "fig6_joints.png",
         "fig7_ee_position.png", "fig8_ee_attitude_error.png", "fig9_base_force.png"]
PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


def rot_z(a):
    c, s = np.cos(a), np.sin(a)
    R = np.zeros((len(a), 3, 3))
    R[:, 0, 0], R[:, 0, 1], R[:, 1, 0], R[:, 1, 1] = c, -s, s, c
    R[:, 2, 2] = 1.0
    return R


def synthetic_log(t_end=10.0, N=1001, n=2):
    t = np.linspace(0.0, t_end, N)
    p_WE_d = np.stack([np.cos(t), np.sin(t), 1.0 + 0.1 * t], axis=1)  # helix
    p_WE = p_WE_d + np.array([0.01, -0.02, 0.005])
    p_WB = p_WE_d + np.array([0.0, 0.0, 0.6])
    j1 = p_WB - np.array([0.0, 0.0, 0.1])
    j2 = 0.5 * (j1 + p_WE)
    r = np.stack([0.3 * np.sin(t + i) for i in range(n)], axis=1)
    u = np.stack([9.81 * (3 + np.sin(t + k)) for k in range(command_layout(n).size)], axis=1)
    return {
        "t": t, "p_WE": p_WE, "R_WE": rot_z(0.2 * t + 0.01), "p_WE_d": p_WE_d,
        "R_WE_d": rot_z(0.2 * t), "p_WB": p_WB, "R_WB": rot_z(0.3 * t),
        "joint_positions": np.stack([j1, j2, p_WE], axis=1),
        "r": r, "r_f": r + 0.01, "r_f_d": r,
        "command": u, "applied": u + 0.1 * np.cos(t)[:, None],
        "ee_position_error": 0.02 * np.exp(-t) + 1e-4,
        "ee_attitude_error": np.full(N, 0.01),
        "xi_norm": np.abs(np.pi * np.cos(0.5 * t)),
        "branch": (np.sin(t) > 0).astype(float),
    }


@pytest.fixture
def log():
    return synthetic_log()


@pytest.fixture(autouse=True)
def close_all():
    yield
    figures._pyplot().close("all")


def lines_with(ax, ls):
    return [ln for ln in ax.get_lines() if ln.get_linestyle() == ls]


def has_line(ax, y, ls):
    return any(np.array_equal(np.asarray(ln.get_ydata(), float), y)
               for ln in lines_with(ax, ls))


# ----- write_figures ------------------------------------------------------------------
def test_write_figures_writes_six_pngs_in_order(log, tmp_path):
    out = tmp_path / "nested" / "figs"  # does not exist yet
    paths = write_figures(log, out)
    assert [p.name for p in paths] == NAMES
    assert all(p.parent == out for p in paths)
    for p in paths:
        assert p.read_bytes()[:8] == PNG_MAGIC
    assert sorted(x.name for x in out.iterdir()) == sorted(NAMES)  # no temporaries left
    assert figures._pyplot().get_fignums() == []  # every figure closed


def test_failed_save_leaves_no_partial_png(log, tmp_path, monkeypatch):
    from matplotlib.figure import Figure

    def broken_savefig(self, fname, **kwargs):
        with open(fname, "wb") as f:
            f.write(PNG_MAGIC)  # a truncated file...
        raise RuntimeError("disk full")  # ...then failure

    monkeypatch.setattr(Figure, "savefig", broken_savefig)
    with pytest.raises(RuntimeError, match="disk full"):
        write_figures(log, tmp_path)
    assert list(tmp_path.iterdir()) == []
    assert figures._pyplot().get_fignums() == []


def test_short_log_before_snapshot_window_uses_last_second(tmp_path):
    short = synthetic_log(t_end=3.0, N=301)
    paths = write_figures(short, tmp_path, snapshot_window=(5.0, 6.0))
    assert [p.name for p in paths] == NAMES
    assert all(p.read_bytes()[:8] == PNG_MAGIC for p in paths)

    fig = _fig_snapshots(short, (5.0, 6.0))
    ax = fig.axes[0]
    red = [ln for ln in ax.get_lines() if to_rgba(ln.get_color()) == to_rgba("red")]
    assert len(red) == 11  # 2.0, 2.1, ..., 3.0 s
    starts = np.array([np.asarray(ln.get_data_3d())[:, 0] for ln in red])
    idx = np.arange(200, 301, 10)
    np.testing.assert_allclose(starts, short["joint_positions"][idx, 0])
    (dashed,) = lines_with(ax, "--")
    np.testing.assert_allclose(np.asarray(dashed.get_data_3d()).T, short["p_WE_d"][200:])


# ----- individual figures -------------------------------------------------------------
def test_snapshots_draw_base_axes_links_and_desired_path(log):
    fig = _fig_snapshots(log, (5.0, 6.0))
    ax = fig.axes[0]  # the overview; then three close-ups and the legend's axes
    assert [a.name for a in fig.axes[:4]] == ["3d"] * 4
    lines = ax.get_lines()
    by_color = {c: [ln for ln in lines if to_rgba(ln.get_color()) == to_rgba(c)]
                for c in figures.BASE_AXIS_COLORS + figures.LINK_COLORS}
    assert all(len(v) == 11 for v in by_color.values())  # 5.0, 5.1, ..., 6.0 s
    k = 550  # t = 5.5 s
    e1 = np.stack([log["p_WB"][k], log["p_WB"][k] + 0.3 * log["R_WB"][k][:, 0]])
    assert any(np.allclose(np.asarray(ln.get_data_3d()).T, e1) for ln in by_color[figures.BASE_AXIS_COLORS[0]])
    link2 = log["joint_positions"][k, 1:3]
    assert any(np.allclose(np.asarray(ln.get_data_3d()).T, link2)
               for ln in by_color["black"])
    (dashed,) = lines_with(ax, "--")
    np.testing.assert_allclose(np.asarray(dashed.get_data_3d()).T, log["p_WE_d"][500:601])
    for label in (ax.get_xlabel(), ax.get_ylabel(), ax.get_zlabel()):
        assert "(m)" in label
    assert ax.get_title()
    legend = [t.get_text() for t in fig.axes[4].get_legend().get_texts()]
    assert {"link 1", "link 2", "desired EE path"} <= set(legend)


def test_snapshot_close_ups_show_one_configuration_at_equal_scale(log):
    fig = _fig_snapshots(log, (5.0, 6.0))
    for ax, k in zip(fig.axes[1:4], (500, 550, 600)):  # t = 5.0, 5.5, 6.0 s
        links = [ln for ln in ax.get_lines()
                 if to_rgba(ln.get_color()) in map(to_rgba, figures.LINK_COLORS)]
        assert len(links) == 2
        np.testing.assert_allclose(np.asarray(links[1].get_data_3d()).T,
                                   log["joint_positions"][k, 1:3])
        assert all(ln.get_linewidth() > figures.LINK_WIDTH for ln in links)
        spans = [np.ptp(lim) for lim in (ax.get_xlim(), ax.get_ylim(), ax.get_zlim())]
        np.testing.assert_allclose(spans, spans[0], rtol=1e-12)  # equal scale
        # The cube holds the robot (base axes and links) and is not much larger.
        drawn = np.concatenate([np.asarray(ln.get_data_3d()).T for ln in ax.get_lines()
                                if ln.get_linestyle() == "-"])
        lo = np.array([lim[0] for lim in (ax.get_xlim(), ax.get_ylim(), ax.get_zlim())])
        assert np.all(drawn >= lo - 1e-12) and np.all(drawn <= lo + spans[0] + 1e-12)
        assert spans[0] <= np.max(np.ptp(drawn, axis=0)) + 2 * figures.CLOSE_UP_MARGIN + 1e-12
        for dashed in lines_with(ax, "--"):  # the path only where it is inside the cube
            path = np.asarray(dashed.get_data_3d()).T
            assert np.all(path >= lo - 1e-12) and np.all(path <= lo + spans[0] + 1e-12)


def test_rf_tracking_one_subplot_per_shape_coordinate(log):
    fig = _fig_rf_tracking(log)
    assert len(fig.axes) == 2
    for i, ax in enumerate(fig.axes):
        assert has_line(ax, log["r_f_d"][:, i], "--")
        assert has_line(ax, log["r_f"][:, i], "-")
        assert "(rad)" in ax.get_ylabel() and "(s)" in ax.get_xlabel()
    assert "r_1^a" in fig.axes[0].get_ylabel() and "r_{2}" in fig.axes[1].get_ylabel()
    assert fig.get_suptitle()


def _close_line(ax, y, ls):
    return any(np.allclose(np.asarray(ln.get_ydata(), float), y, atol=1e-12)
               for ln in lines_with(ax, ls))


def test_joints_beside_their_references(log):
    fig = _fig_joints(log)
    (ax,) = fig.axes
    assert len(ax.get_lines()) == 4
    for i in range(2):
        assert has_line(ax, log["r"][:, i], "-")
    # r_f = r + 0.01 in the synthetic log: phi = 0.01, so r1,d = r1a,d - 0.01; r2,d = r_f_d.
    assert _close_line(ax, log["r_f_d"][:, 0] - 0.01, "--")
    assert _close_line(ax, log["r_f_d"][:, 1], "--")
    legend = [t.get_text() for t in ax.get_legend().get_texts()]
    assert legend == ["$r_{1}$", "$r_{1,d}$", "$r_{2}$", "$r_{2,d}$"]
    assert "(rad)" in ax.get_ylabel() and "(s)" in ax.get_xlabel()


def test_ee_position_xyz_references_and_error(log):
    fig = _fig_ee_position(log)
    assert len(fig.axes) == 4
    for k, ax in enumerate(fig.axes[:3]):
        assert has_line(ax, log["p_WE_d"][:, k], "--")
        assert has_line(ax, log["p_WE"][:, k], "-")
        assert "(m)" in ax.get_ylabel() and "(s)" in ax.get_xlabel()
    err_ax = fig.axes[3]
    assert has_line(err_ax, log["ee_position_error"], "-")
    assert "(m)" in err_ax.get_ylabel()
    assert err_ax.get_yscale() == "log"


def test_ee_position_error_linear_scale_when_zero(log):
    log["ee_position_error"][0] = 0.0
    assert _fig_ee_position(log).axes[3].get_yscale() == "linear"


def test_ee_attitude_error_and_xi_with_pi_and_branch(log):
    fig = _fig_ee_attitude_error(log)
    assert len(fig.axes) == 2
    ax_e, ax_x = fig.axes
    assert has_line(ax_e, log["ee_attitude_error"], "-")
    assert has_line(ax_x, log["xi_norm"], "-")
    assert all("(rad)" in ax.get_ylabel() for ax in fig.axes)
    assert any(np.allclose(ln.get_ydata(), np.pi) for ln in ax_x.get_lines())
    assert any(np.allclose(ln.get_ydata(), np.pi + 0.1) for ln in ax_x.get_lines())
    legend = [t.get_text() for t in ax_x.get_legend().get_texts()]
    assert r"$\pi$" in legend and any("delta" in text for text in legend)
    assert len(ax_x.collections) == 1  # the shaded extended-branch intervals
    assert "EE" in ax_e.get_ylabel() and "R_{0,d}" in ax_x.get_title()


def test_ee_attitude_error_marks_the_jumps_and_only_what_is_drawn(log):
    log["branch"] = np.zeros_like(log["branch"])
    fig = _fig_ee_attitude_error(log, delta=0.2, jumps=[(1.5, np.pi + 0.2)])
    ax_x = fig.axes[1]
    assert any(np.allclose(ln.get_ydata(), np.pi + 0.2) for ln in ax_x.get_lines())
    (marker,) = [ln for ln in ax_x.get_lines() if ln.get_marker() == "x"]
    np.testing.assert_allclose(np.ravel(marker.get_xydata()), [1.5, np.pi + 0.2])
    legend = [t.get_text() for t in ax_x.get_legend().get_texts()]
    assert not any("branch" in text for text in legend) and len(ax_x.collections) == 0


def test_base_force_applied_solid_command_dashed(log):
    fig = _fig_base_force(log)
    assert len(fig.axes) == 2
    for k, ax in enumerate(fig.axes):
        assert has_line(ax, log["command"][:, k], "--")
        assert has_line(ax, log["applied"][:, k], "-")
        assert "(N)" in ax.get_ylabel() and "(s)" in ax.get_xlabel()


def test_failed_builder_closes_its_figure_and_writes_nothing(log, tmp_path):
    # Too few reference columns: Fig. 5 fails after creating its figure, Fig. 4 is done.
    log["r_f_d"] = log["r_f_d"][:, :1]
    with pytest.raises(IndexError):
        write_figures(log, tmp_path)
    assert [p.name for p in tmp_path.iterdir()] == ["fig4_snapshots.png"]
    assert figures._pyplot().get_fignums() == []


# ----- layout: legends beside the data, the frame note --------------------------------
TIME_FIGURES = [_fig_rf_tracking, _fig_joints, _fig_ee_position, _fig_ee_attitude_error,
                _fig_base_force]


def _legends_and_their_axes(fig):
    return [(ax.get_legend(), ax) for ax in fig.axes if ax.get_legend() is not None]


@pytest.mark.parametrize("build", TIME_FIGURES, ids=lambda b: b.__name__)
def test_time_figure_legends_lie_outside_every_axes_and_inside_the_figure(log, build):
    fig = build(log)
    fig.canvas.draw()
    renderer = fig.canvas.get_renderer()
    legends = _legends_and_their_axes(fig)
    assert legends
    figure_box = fig.bbox
    for legend, _ in legends:
        box = legend.get_window_extent(renderer)
        for ax in fig.axes:
            assert not box.overlaps(ax.get_window_extent(renderer)), build.__name__
        assert figure_box.x0 <= box.x0 and box.x1 <= figure_box.x1 + 0.5


def test_compare_figure_legend_lies_outside_its_axes():
    from drake_aerial.experiments.compare_figures import _fig_error
    t = np.linspace(0.0, 4.0, 401)
    results = {name: {"t": t, "ee_position_error": 0.01 + 0.1 * np.exp(-t) * (1 + i)}
               for i, name in enumerate(("paper", "quadrotor"))}
    fig = _fig_error(results, "ee_position_error", "m", "title", log=True)
    fig.canvas.draw()
    ((legend, ax),) = _legends_and_their_axes(fig)
    renderer = fig.canvas.get_renderer()
    assert not legend.get_window_extent(renderer).overlaps(ax.get_window_extent(renderer))
    assert figures.FRAME_NOTE in [text.get_text() for text in fig.texts]


@pytest.mark.parametrize("build", TIME_FIGURES + [_fig_snapshots], ids=lambda b: b.__name__)
def test_every_figure_says_its_world_is_z_up(log, build):
    fig = build(log)
    assert figures.FRAME_NOTE in [text.get_text() for text in fig.texts]
    assert "z-up" in figures.FRAME_NOTE and "z-down" in figures.FRAME_NOTE


def test_lay_out_is_tight_layout_measuring_each_axes_once(log, monkeypatch):
    """The same subplot parameters, to the bit, as tight_layout with the note's rect on the
    same figure; each axes' tight box measured once instead of twice; the axes' own
    get_tightbbox back afterwards."""
    from matplotlib.axes import Axes

    monkeypatch.setattr(figures, "lay_out", lambda fig: None)  # built, not laid out
    first, second = _fig_ee_position(log), _fig_ee_position(log)
    monkeypatch.undo()
    calls = []
    measure = Axes.get_tightbbox

    def counted(self, *args, **kwargs):
        calls.append(self)
        return measure(self, *args, **kwargs)

    monkeypatch.setattr(Axes, "get_tightbbox", counted)
    first.tight_layout(rect=figures.NOTE_RECT)
    assert len(calls) == 2 * len(first.axes)  # what lay_out saves
    calls.clear()
    figures.lay_out(second)
    assert sorted(map(id, calls)) == sorted(map(id, second.axes))
    for name in ("left", "right", "bottom", "top", "wspace", "hspace"):
        assert getattr(second.subplotpars, name) == getattr(first.subplotpars, name), name
    assert all("get_tightbbox" not in vars(ax) for ax in second.axes)
