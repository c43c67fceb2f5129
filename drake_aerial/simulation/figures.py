"""Figures 4-9 of Yu & Lippiello drawn from a simulation log (see ``write_figures``).

Each figure has a builder ``_fig_*(log) -> Figure`` so tests can inspect the artists;
``write_figures`` renders them all off-screen (Agg) and writes each PNG atomically.
"""

from __future__ import annotations

import pathlib

import numpy as np

from drake_aerial.atomic import atomic_path
from drake_aerial.math.allocation import STATUS_LAYOUT
from drake_aerial.simulation import figure_renderers

DPI = 110
SNAPSHOT_PERIOD = 0.1  # s, between drawn configurations in Fig. 4
SNAPSHOT_WINDOW = (5.0, 6.0)  # s, Fig. 4's window (the last 1 s of a shorter log)
#: What Fig. 4 reads of a log.
SNAPSHOT_KEYS = ("t", "p_WB", "R_WB", "joint_positions", "p_WE_d")
BASE_AXIS_LENGTH = 0.3  # m
# The paper's cyan, green, blue for R0 e1, R0 e2, R0 e3 ("c" is a cyan dark enough to read
# on white).
BASE_AXIS_COLORS = ("c", "green", "blue")
BASE_AXIS_WIDTH = 1.5  # points
LINK_COLORS = ("red", "black")  # links 1 and 2; further links use OTHER_LINK_COLOR
OTHER_LINK_COLOR = "gray"
LINK_WIDTH = 3.5  # points, in the overview of Fig. 4
CLOSE_UP_LINK_WIDTH = 6.0  # points, in its close-up of one configuration
CLOSE_UP_MARGIN = 0.05  # m: the close-up's cube holds the robot and this much around it
OVERVIEW_VIEW = {"elev": 20.0, "azim": -100.0}  # deg: across the path, slightly above
REF = "--"  # line style of every reference / command signal
DEFAULT_DELTA = 0.1  # rad: ControllerConfig.delta's default (the hysteresis of eq. 25)
# Printed in a corner of every figure: the frame the quantities are in.
FRAME_NOTE = "world frame z-up, gravity along -z (the paper's figures are drawn z-down)"
LEGEND_FONTSIZE = 8


def _pyplot():
    # Select Agg before pyplot is first imported so no display is ever required.
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    return plt


def frame_note(fig) -> None:
    """Writes FRAME_NOTE in the figure's bottom-right corner (below the axes: lay the
    figure out with `lay_out`)."""
    fig.text(0.995, 0.005, FRAME_NOTE, ha="right", va="bottom", fontsize=7, color="0.3")


NOTE_RECT = (0.0, 0.03, 1.0, 1.0)  # tight_layout's rect: a strip at the bottom for the note


def lay_out(fig) -> None:
    """``fig.tight_layout(rect=NOTE_RECT)``, each axes' tight box measured once: given a
    rect, tight_layout measures every axes twice (a second time to fit them all in the
    rect) with nothing changed in between, for the same box, and the measure (ticks,
    tick labels, legends) is most of its time. The layout is tight_layout's, to the
    bit."""
    measured = {}

    def once(ax):
        measure = ax.get_tightbbox

        def get_tightbbox(*args, **kwargs):
            if len(args) != 1 or kwargs != {"for_layout_only": True}:
                return measure(*args, **kwargs)  # not tight_layout's measure
            key = (id(ax), id(args[0]))
            if key not in measured:
                measured[key] = measure(*args, **kwargs)
            return measured[key]
        return get_tightbbox

    for ax in fig.axes:
        ax.get_tightbbox = once(ax)
    try:
        fig.tight_layout(rect=NOTE_RECT)
    finally:
        for ax in fig.axes:
            del ax.get_tightbbox  # the class's again


def legend_outside(ax, **kwargs):
    """The axes' legend to the right of its frame, top-aligned: never over the data."""
    kwargs.setdefault("fontsize", LEGEND_FONTSIZE)
    return ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), borderaxespad=0.0,
                     **kwargs)


def _snapshot_window(t: np.ndarray, window: tuple[float, float]) -> tuple[float, float]:
    """The requested window, or the last 1 s of the log when the log ends before it."""
    t0, t1 = float(window[0]), float(window[1])
    if t[-1] < t1:
        t1 = float(t[-1])
        t0 = t1 - 1.0
    return max(t0, float(t[0])), t1


def snapshot_log(log: dict, snapshot_window=SNAPSHOT_WINDOW) -> dict:
    """What Fig. 4 draws of ``log``: its SNAPSHOT_KEYS, the samples of the window and one
    on each side of it (the nearest samples to its times are among them); Fig. 4 of this
    is Fig. 4 of ``log``, and this of this is this. A log of a run that has passed the
    window by one sample gives the same as the whole run's."""
    t = np.asarray(log["t"], float)
    t0, t1 = _snapshot_window(t, snapshot_window)
    lo = max(int(np.searchsorted(t, t0 - 1e-9, "left")) - 1, 0)
    hi = min(int(np.searchsorted(t, t1 + 1e-9, "right")) + 1, len(t))
    return {key: np.asarray(log[key])[lo:hi] for key in SNAPSHOT_KEYS}


def _nearest_indices(t: np.ndarray, times: np.ndarray) -> np.ndarray:
    idx = np.clip(np.searchsorted(t, times), 1, len(t) - 1)
    # Step back where the left neighbour is closer than the right one.
    idx -= (times - t[idx - 1]) < (t[idx] - times)
    return np.unique(idx)


def _cube_around(ax, points: np.ndarray, margin: float = 0.0):
    """Equal scale on x, y, z: a cube that holds ``points`` (plus ``margin``); returns
    its lower and upper corners."""
    lo, hi = points.min(axis=0) - margin, points.max(axis=0) + margin
    mid, half = 0.5 * (lo + hi), 0.5 * float(np.max(hi - lo))
    ax.set_xlim(mid[0] - half, mid[0] + half)
    ax.set_ylim(mid[1] - half, mid[1] + half)
    ax.set_zlim(mid[2] - half, mid[2] + half)
    ax.set_box_aspect((1.0, 1.0, 1.0))
    return mid - half, mid + half


def _run_containing(mask: np.ndarray, i: int):
    """The slice of the run of True in ``mask`` that holds index i (None if mask[i] is
    False)."""
    if not mask[i]:
        return None
    start, stop = i, i + 1
    while start > 0 and mask[start - 1]:
        start -= 1
    while stop < len(mask) and mask[stop]:
        stop += 1
    return slice(start, stop)


def _set_box_from_data(ax, points: np.ndarray, zoom: float = 1.0) -> None:
    """Equal scale on x, y, z, the box shaped as the points' extent (no empty slab)."""
    lo, hi = points.min(axis=0), points.max(axis=0)
    # A flat coordinate would give a zero-thickness box; keep a small minimum extent.
    span = np.maximum(hi - lo, 0.15 * max(float(np.max(hi - lo)), 1e-3))
    mid = 0.5 * (lo + hi)
    ax.set_xlim(mid[0] - span[0] / 2, mid[0] + span[0] / 2)
    ax.set_ylim(mid[1] - span[1] / 2, mid[1] + span[1] / 2)
    ax.set_zlim(mid[2] - span[2] / 2, mid[2] + span[2] / 2)
    ax.set_box_aspect(tuple(span), zoom=zoom)


def _label_3d(ax, bins=(4, 4, 4)) -> None:
    from matplotlib.ticker import MaxNLocator
    for axis, name, n in zip((ax.xaxis, ax.yaxis, ax.zaxis), "xyz", bins):
        axis.set_major_locator(MaxNLocator(nbins=n))   # ticks that do not collide
        axis.set_label_text(f"{name} (m)")
        axis.labelpad = 8
    ax.tick_params(labelsize=8)


def _draw_base_axes(ax, p_WB, R_WB, width: float) -> list:
    """R0 e1, R0 e2, R0 e3 of one sample from the base origin; returns the segments."""
    drawn = []
    for axis, color in enumerate(BASE_AXIS_COLORS):
        seg = np.stack([p_WB, p_WB + BASE_AXIS_LENGTH * R_WB[:, axis]])
        ax.plot(*seg.T, color=color, lw=width)
        drawn.append(seg)
    return drawn


def _draw_links(ax, joints, width: float) -> list:
    """The links of one sample (``joints``: the joint origins, then the EE); returns the
    segments."""
    drawn = []
    for i in range(len(joints) - 1):
        seg = joints[i:i + 2]
        color = LINK_COLORS[i] if i < len(LINK_COLORS) else OTHER_LINK_COLOR
        ax.plot(*seg.T, color=color, lw=width, solid_capstyle="round")
        drawn.append(seg)
    return drawn


def _close_up(ax, t, k, p_WB, R_WB, joints, path_d) -> None:
    """One configuration (sample k) in a cube around the robot, at equal scale."""
    robot = np.concatenate(_draw_base_axes(ax, p_WB[k], R_WB[k], 2 * BASE_AXIS_WIDTH)
                           + _draw_links(ax, joints[k], CLOSE_UP_LINK_WIDTH))
    lo, hi = _cube_around(ax, robot, margin=CLOSE_UP_MARGIN)
    # The desired path's run through the cube around sample k (3-D axes do not clip).
    inside = np.all((path_d >= lo) & (path_d <= hi), axis=1)
    run = _run_containing(inside, int(np.argmin(np.linalg.norm(path_d - joints[k][-1],
                                                                axis=1))))
    if run is not None:
        ax.plot(*path_d[run].T, REF, color="magenta", lw=1.5)
    _label_3d(ax)
    ax.set_title(f"t = {t[k]:.2f} s, close up", fontsize=10)


def _fig_snapshots(log: dict, snapshot_window=SNAPSHOT_WINDOW):
    """Fig. 4: base frame and arm links every 0.1 s, with the desired EE path (top), and
    the configurations at the start, middle and end of the window close up (bottom).
    Drawn from `snapshot_log`, the same for a log and for what it has of the window."""
    plt = _pyplot()
    from matplotlib.lines import Line2D
    log = snapshot_log(log, snapshot_window)
    t = np.asarray(log["t"], float)
    t0, t1 = _snapshot_window(t, snapshot_window)
    times = np.arange(t0, t1 + 1e-9, SNAPSHOT_PERIOD)
    p_WB, R_WB = np.asarray(log["p_WB"], float), np.asarray(log["R_WB"], float)
    joints = np.asarray(log["joint_positions"], float)
    n_links = joints.shape[1] - 1
    fig = plt.figure(figsize=(11, 8.5))
    figure_renderers.attach(fig)
    rows = fig.add_gridspec(2, 1, height_ratios=(1.0, 1.0), left=0.0, right=0.96,
                            bottom=0.04, top=0.93, hspace=0.05)
    top = rows[0].subgridspec(1, 2, width_ratios=(4.0, 1.0), wspace=0.0)
    bottom = rows[1].subgridspec(1, 3, wspace=0.25)
    ax = fig.add_subplot(top[0], projection="3d")
    ax.view_init(**OVERVIEW_VIEW)
    indices = _nearest_indices(t, times)
    drawn = []
    # The base axes first, then the links over them (thicker: the arm is short beside
    # the path).
    for k in indices:
        drawn += _draw_base_axes(ax, p_WB[k], R_WB[k], BASE_AXIS_WIDTH)
    for k in indices:
        drawn += _draw_links(ax, joints[k], LINK_WIDTH)
    in_window = (t >= t0 - 1e-9) & (t <= t1 + 1e-9)
    path_d = np.asarray(log["p_WE_d"], float)[in_window]
    ax.plot(*path_d.T, REF, color="magenta", lw=1.2)
    drawn.append(path_d)
    _set_box_from_data(ax, np.concatenate(drawn), zoom=1.35)
    _label_3d(ax, bins=(6, 2, 4))  # y is seen nearly edge-on
    ax.set_title(f"every {SNAPSHOT_PERIOD:g} s, t = {t0:.2f}-{t1:.2f} s (equal scale)",
                 fontsize=10)
    for column, when in enumerate((t0, 0.5 * (t0 + t1), t1)):
        k = int(_nearest_indices(t, np.array([when]))[0])
        _close_up(fig.add_subplot(bottom[column], projection="3d"), t, k, p_WB, R_WB,
                  joints, path_d)
    fig.suptitle("Fig. 4: snapshots of the base frame and the arm")
    # Proxy handles: one legend entry per colour instead of one per snapshot.
    handles = [Line2D([], [], color=c, lw=2.0, label=f"base $R_0 e_{i + 1}$")
               for i, c in enumerate(BASE_AXIS_COLORS)]
    handles += [Line2D([], [], color=c, lw=LINK_WIDTH, label=f"link {i + 1}")
                for i, c in enumerate(LINK_COLORS[:n_links])]
    if n_links > len(LINK_COLORS):
        handles.append(Line2D([], [], color=OTHER_LINK_COLOR, lw=LINK_WIDTH,
                              label=f"links {len(LINK_COLORS) + 1}+"))
    handles.append(Line2D([], [], ls=REF, color="magenta", label="desired EE path"))
    legend_axes = fig.add_subplot(top[1])
    legend_axes.axis("off")
    legend_axes.legend(handles=handles, loc="center left", fontsize=9)
    frame_note(fig)
    return fig


#: Figures of `_time_subplots` made ahead (`rehearse`), by its arguments: each is taken
#: by the first figure that asks for the same.
_ready: dict[tuple, list] = {}
#: While `rehearse` draws: the arguments of the `_time_subplots` it asked for.
_asked: list | None = None
#: Major ticks made ahead on each axis of a figure made ahead (a figure of `simulate` has
#: up to 8 on an axis; one it does not use is never drawn).
READY_TICKS = 10


def _time_subplots(n_rows: int, title: str, height: float = 2.2):
    if _asked is not None:
        _asked.append((n_rows, title, height))
    ready = _ready.get((n_rows, title, height))
    if ready:
        return ready.pop()
    return _new_time_subplots(n_rows, title, height)


def _new_time_subplots(n_rows: int, title: str, height: float):
    plt = _pyplot()
    fig, axes = plt.subplots(n_rows, 1, sharex=True, squeeze=False,
                             figsize=(9, 1.2 + height * n_rows))
    figure_renderers.attach(fig)
    fig.suptitle(title)
    frame_note(fig)
    for ax in axes[:, 0]:
        ax.set_xlabel("t (s)")
        ax.grid(True, alpha=0.3)
    return fig, list(axes[:, 0])


def _make_ready(n_rows: int, title: str, height: float) -> None:
    """A figure of `_time_subplots` made ahead, its ticks too."""
    fig, axes = _new_time_subplots(n_rows, title, height)
    for ax in axes:
        ax.xaxis.get_major_ticks(READY_TICKS)
        ax.yaxis.get_major_ticks(READY_TICKS)
    _ready.setdefault((n_rows, title, height), []).append((fig, axes))


def _shape_label(i: int) -> str:
    return "r_1^a" if i == 0 else f"r_{{{i + 1}}}"


def _fig_rf_tracking(log: dict):
    """Fig. 5: shape coordinates r_f against their references r_f_d."""
    t = np.asarray(log["t"], float)
    r_f, r_f_d = np.asarray(log["r_f"], float), np.asarray(log["r_f_d"], float)
    fig, axes = _time_subplots(r_f.shape[1], "Fig. 5: shape coordinate tracking")
    for i, ax in enumerate(axes):
        name = _shape_label(i)
        ax.plot(t, r_f[:, i], label=f"${name}$")
        ax.plot(t, r_f_d[:, i], REF, label=f"${name}$ reference")
        ax.set_ylabel(f"${name}$ (rad)")
        legend_outside(ax)
    lay_out(fig)
    return fig


def joint_references(log: dict) -> np.ndarray:
    """r_d(t): r1,d = r1a,d - phi with phi = r1a - r1 of the actual base attitude (r1a =
    r1 + phi, eq. 10), so r1 - r1,d is the controlled error r1a - r1a,d, on r1a,d's branch;
    r2..rn,d are the shape references themselves."""
    r, r_f, r_f_d = (np.asarray(log[k], float) for k in ("r", "r_f", "r_f_d"))
    r_d = r_f_d.copy()
    r_d[:, 0] = r_f_d[:, 0] - (r_f[:, 0] - r[:, 0])
    return r_d


def _fig_joints(log: dict):
    """Fig. 6: joint angles r(t), each beside its reference r_d(t) (dashed)."""
    t, r = np.asarray(log["t"], float), np.asarray(log["r"], float)
    r_d = joint_references(log)
    fig, (ax,) = _time_subplots(1, "Fig. 6: joint angles and their references", height=4.0)
    for i in range(r.shape[1]):
        (line,) = ax.plot(t, r[:, i], label=f"$r_{{{i + 1}}}$")
        ax.plot(t, r_d[:, i], REF, color=line.get_color(), label=f"$r_{{{i + 1},d}}$")
    ax.set_ylabel("joint angle (rad)")
    legend_outside(ax)
    lay_out(fig)
    return fig


def _fig_ee_position(log: dict):
    """Fig. 7: EE position against its reference, and the position error norm."""
    t = np.asarray(log["t"], float)
    p, p_d = np.asarray(log["p_WE"], float), np.asarray(log["p_WE_d"], float)
    err = np.asarray(log["ee_position_error"], float)
    fig, axes = _time_subplots(4, "Fig. 7: end-effector position")
    for k, (ax, name) in enumerate(zip(axes[:3], "xyz")):
        ax.plot(t, p[:, k], label=f"${name}_E$")
        ax.plot(t, p_d[:, k], REF, label=f"${name}_E^d$")
        ax.set_ylabel(f"{name} (m)")
        legend_outside(ax)
    axes[3].plot(t, err, color="tab:red")
    axes[3].set_ylabel("position error (m)")
    # Log scale shows convergence over decades, but is undefined for zero samples.
    if err.size and np.all(np.isfinite(err)) and np.all(err > 0):
        axes[3].set_yscale("log")
    lay_out(fig)
    return fig


def _fig_force_task(log: dict):
    """A force task: the normal force (contact results and wrist sensor) against the
    desired one, the tangential end-effector position error and the loop's offset, and
    the contact state; the press window shaded."""
    t = np.asarray(log["t"], float)
    start, end = np.asarray(log["press_window"], float)
    fig, (ax_f, ax_p, ax_c) = _time_subplots(3, "Force task: normal force and contact")
    ax_f.plot(t, log["normal_force"], label="contact results")
    ax_f.plot(t, log["normal_force_sensed"], lw=0.8, alpha=0.7, label="wrist sensor")
    ax_f.plot(t, log["normal_force_desired"], REF, color="k", label="desired")
    ax_f.set_ylabel("normal force (N)")
    tangential = np.asarray(log["tangential_error"], float)
    ax_p.plot(t, 100.0 * np.linalg.norm(tangential, axis=1), color="tab:red",
              label="|tangential EE error|")
    ax_p.plot(t, 100.0 * np.asarray(log["force_offset"], float), REF, color="tab:green",
              label="loop offset along -n")
    ax_p.set_ylabel("cm")
    ax_c.step(t, np.asarray(log["in_contact"], float), where="post", color="tab:purple",
              label="in contact")
    ax_c.set_ylim(-0.1, 1.1)
    ax_c.set_yticks([0, 1])
    ax_c.set_ylabel("contact")
    for ax in (ax_f, ax_p, ax_c):
        ax.axvspan(start, end, color="0.9", zorder=0)
        legend_outside(ax)
    lay_out(fig)
    return fig


def _fig_ee_attitude_error(log: dict, delta: float = DEFAULT_DELTA, jumps=()):
    """Fig. 8: the end effector's attitude error (top), and the base's hybrid error
    |xi_e| of R0,d^T R0 (bottom) with pi + delta, where the jump fires, and the jumps
    ((time, |xi_e| before) pairs, as ``SimulationResult.jumps``)."""
    t = np.asarray(log["t"], float)
    err = np.asarray(log["ee_attitude_error"], float)
    xi, branch = np.asarray(log["xi_norm"], float), np.asarray(log["branch"]) > 0.5
    fig, (ax_e, ax_x) = _time_subplots(2, "Fig. 8: attitude errors", height=3.0)
    ax_e.plot(t, err, color="tab:red")
    ax_e.set_ylabel("EE attitude error (rad)")
    ax_e.set_title(r"end effector: angle of $R_{E,d}^T R_E$", fontsize=9)
    ax_x.plot(t, xi, color="tab:blue", label=r"$|\xi_e|$")
    ax_x.set_title(r"base: hybrid error $\xi_e$ of $R_{0,d}^T R_0$ (the shape law's)",
                   fontsize=9)
    if branch.any():
        # Shade (rather than plot) the branch: it is a 0/1 flag, not a quantity in rad.
        ax_x.fill_between(t, 0, 1, where=branch, transform=ax_x.get_xaxis_transform(),
                          color="orange", alpha=0.25, step="mid", label="extended branch")
    ax_x.axhline(np.pi, ls=":", color="gray", label=r"$\pi$")
    ax_x.axhline(np.pi + delta, ls="--", color="black", lw=0.8,
                 label=rf"$\pi + \delta$ = {np.pi + delta:.3g} (jump)")
    if jumps:
        times, norms = zip(*jumps)
        ax_x.plot(times, norms, "kx", ms=7, label=r"jump ($|\xi_e|$ before)")
    # pi is left off the EE subplot: it would squash the (usually small) tracking error.
    ax_x.set_ylabel(r"$|\xi_e|$ (rad)")
    legend_outside(ax_x)
    lay_out(fig)
    return fig


def _fig_base_force(log: dict):
    """Fig. 9: base thrust components, applied (after actuator lag) against command."""
    t = np.asarray(log["t"], float)
    cmd, app = np.asarray(log["command"], float), np.asarray(log["applied"], float)
    fig, axes = _time_subplots(2, "Fig. 9: base force", height=3.0)
    for k, (ax, name) in enumerate(zip(axes, (r"F_{0,z_1}", r"F_{0,z_1^\perp}"))):
        ax.plot(t, app[:, k], label=f"${name}$ applied")
        ax.plot(t, cmd[:, k], REF, label=f"${name}$ command")
        ax.set_ylabel(f"${name}$ (N)")
        legend_outside(ax)
    lay_out(fig)
    return fig


def _fig_rotor_thrusts(log: dict):
    """The rotor platform's thrusts (solid) against the allocated ones (dashed), with
    the bounds, and the allocation's scale s (1: exact)."""
    t = np.asarray(log["t"], float)
    thrusts = np.asarray(log["rotor_thrusts"], float)
    commands = np.asarray(log["rotor_thrust_commands"], float)
    bounds = np.asarray(log["rotor_thrust_bounds"], float)
    fig, (ax_f, ax_s) = _time_subplots(2, "rotor thrusts", height=3.0)
    for i in range(thrusts.shape[1]):
        line, = ax_f.plot(t, thrusts[:, i], lw=1.0, label=f"rotor {i}")
        ax_f.plot(t, commands[:, i], REF, lw=0.7, color=line.get_color())
    for value in np.unique(bounds):
        ax_f.axhline(value, color="k", lw=0.8)
    ax_f.set_ylabel("thrust (N)")
    legend_outside(ax_f)
    ax_s.plot(t, STATUS_LAYOUT.block(np.asarray(log["allocation_status"], float), "scale"),
              "k", lw=1.0)
    ax_s.set_ylabel("allocation scale s")
    ax_s.set_ylim(-0.05, 1.05)
    lay_out(fig)
    return fig


def _fig_estimation(log: dict):
    """Flown on the sensors: the base position and attitude estimation errors per axis
    (the truth less the estimate; the attitude in the filter's base-frame error) against
    the filter's 3-sigma bounds, and its NEES (9 when consistent)."""
    t = np.asarray(log["t"], float)
    std = np.asarray(log["estimation_std"], float)
    fig, (ax_p, ax_R, ax_n) = _time_subplots(3, "State estimate vs truth (3-sigma bounds)")
    for ax, key, columns, scale, unit in (
            (ax_p, "estimation_position_error", slice(0, 3), 1000.0, "mm"),
            (ax_R, "estimation_attitude_error", slice(6, 9), 180.0 / np.pi, "deg")):
        error = scale * np.asarray(log[key], float)
        bound = 3.0 * scale * std[:, columns]
        for i, axis in enumerate("xyz"):
            line, = ax.plot(t, error[:, i], lw=0.8, label=f"{axis} error")
            ax.plot(t, bound[:, i], REF, color=line.get_color(), lw=0.6,
                    label=f"+-3 sigma {axis}")
            ax.plot(t, -bound[:, i], REF, color=line.get_color(), lw=0.6)
        ax.set_ylabel(f"{'position' if ax is ax_p else 'attitude'} ({unit})")
        legend_outside(ax)
    nees = np.asarray(log["estimation_nees"], float)
    ax_n.plot(t, nees, color="tab:purple", lw=0.8, label="NEES (p, v, theta)")
    ax_n.axhline(9.0, color="k", ls=REF, label="9 (its dimension)")
    if nees.size and np.all(np.isfinite(nees)) and np.all(nees > 0):
        ax_n.set_yscale("log")
    ax_n.set_ylabel("NEES")
    legend_outside(ax_n)
    lay_out(fig)
    return fig


def _save_atomic(fig, path: pathlib.Path) -> None:
    """Save ``fig`` to ``path`` via a temporary file so readers never see a partial PNG."""
    plt = _pyplot()
    # tight_layout leaves a placeholder layout engine, for which savefig would lay the
    # figure out once more (a draw without rendering) with nothing left to adjust.
    fig.set_layout_engine(None)
    try:
        with atomic_path(path) as tmp:
            fig.savefig(tmp, format="png", dpi=DPI)
    finally:
        plt.close(fig)


def figure_names(log: dict) -> list[str]:
    """The files `write_figures` writes for ``log``, in its order: Figs. 4-9, and the
    rotor thrusts (a rotor platform), the force task (a force task), the estimate against
    the truth (flown on the sensors)."""
    names = ["fig4_snapshots.png", "fig5_rf_tracking.png", "fig6_joints.png",
             "fig7_ee_position.png", "fig8_ee_attitude_error.png", "fig9_base_force.png"]
    if "rotor_thrusts" in log:  # a rotor platform
        names.append("fig10_rotor_thrusts.png")
    if "normal_force" in log:  # a force task
        names.append("fig11_force_task.png")
    if "estimation_nees" in log:  # flown on the sensors
        names.append("fig12_estimation.png")
    return names


def _build(log: dict, name: str, *, snapshot_window, delta: float, jumps):
    """The figure ``name`` of ``log``, laid out (a builder that fails closes what it
    opened)."""
    builders = {
        "fig4_snapshots.png": lambda lg: _fig_snapshots(lg, snapshot_window),
        "fig5_rf_tracking.png": _fig_rf_tracking,
        "fig6_joints.png": _fig_joints,
        "fig7_ee_position.png": _fig_ee_position,
        "fig8_ee_attitude_error.png": lambda lg: _fig_ee_attitude_error(lg, delta, jumps),
        "fig9_base_force.png": _fig_base_force,
        "fig10_rotor_thrusts.png": _fig_rotor_thrusts,
        "fig11_force_task.png": _fig_force_task,
        "fig12_estimation.png": _fig_estimation,
    }
    plt = _pyplot()
    open_before = set(plt.get_fignums()) - _ready_numbers()
    try:
        return builders[name](log)
    except BaseException:
        # A builder that fails half-way would otherwise leak its figure in pyplot.
        for num in set(plt.get_fignums()) - open_before - _ready_numbers():
            plt.close(num)
        raise


def _ready_numbers() -> set:
    return {fig.number for ready in _ready.values() for fig, _ in ready}


def write_figure(log: dict, out_dir: pathlib.Path, name: str, *,
                 snapshot_window=SNAPSHOT_WINDOW, delta: float = DEFAULT_DELTA,
                 jumps=()) -> pathlib.Path:
    """Write the figure ``name`` (one of `figure_names`) into ``out_dir`` (which exists),
    as `write_figures` does; return its path."""
    fig = _build(log, name, snapshot_window=snapshot_window, delta=delta, jumps=jumps)
    path = pathlib.Path(out_dir) / name
    _save_atomic(fig, path)
    return path


def rehearse(log: dict, name: str, *, delta: float = DEFAULT_DELTA) -> None:
    """Draws the figure ``name`` of ``log`` (a stand-in: the real run's keys and shapes)
    as `write_figure` does (its layout, then its drawing at the PNG's dpi) but writes
    nothing, and quietly: what a stand-in's flat lines may make numpy or matplotlib warn
    of is not the run's. In a process whose renderers are pooled
    (`figure_renderers.pool`) the real figure then finds its text laid out, and its axes
    made (`_time_subplots`'s figure with its ticks: the stand-in has the run's shapes, so
    the real figure asks for the same)."""
    import warnings

    global _asked
    with warnings.catch_warnings(), np.errstate(all="ignore"):
        warnings.simplefilter("ignore")
        _asked = []
        try:
            fig = _build(log, name, snapshot_window=SNAPSHOT_WINDOW, delta=delta, jumps=())
            asked, _asked = _asked, None
        finally:
            _asked = None
        try:
            fig.set_layout_engine(None)
            fig.set_dpi(DPI)  # savefig's drawing, without the PNG
            fig.canvas.draw()
        finally:
            _pyplot().close(fig)
    if figure_renderers.pooled():  # a worker: the real figure's axes, made ahead
        for arguments in asked:
            _make_ready(*arguments)


def write_figures(log: dict, out_dir: pathlib.Path, *, snapshot_window=SNAPSHOT_WINDOW,
                  delta: float = DEFAULT_DELTA, jumps=()) -> list[pathlib.Path]:
    """Write Figs. 4-9 as PNGs into ``out_dir`` (created if needed), and with a rotor
    platform its thrusts (fig10_rotor_thrusts.png), with a force task fig11_force_task.png
    and flown on the sensors the estimate against the truth (fig12_estimation.png);
    return their paths.
    ``delta`` (controller.delta) and ``jumps`` (SimulationResult.jumps) are marked in
    Fig. 8."""
    out_dir = pathlib.Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    return [write_figure(log, out_dir, name, snapshot_window=snapshot_window, delta=delta,
                         jumps=jumps) for name in figure_names(log)]


def warm() -> None:
    """Readies this process to draw the figures: imports pyplot and the 3-D axes of Fig. 4
    and draws a small throwaway figure of the same kinds of artists (a log axis, mathtext,
    a legend, a 3-D axes, tight_layout, a PNG), which loads the fonts, builds the mathtext
    parser and takes every other first-use cost. A worker process that will draw the
    figures does it while the simulation runs; the figures' files are the same either way."""
    import io

    import mpl_toolkits.mplot3d  # noqa: F401 - Fig. 4's axes
    fig, _ = _time_subplots(1, "warm-up")
    ax = fig.axes[0]
    ax.plot([0.0, 1.0], [1e-2, 1.0], REF, label=r"$x_E^d$, $F_{0,z_1^\perp}$")
    ax.set_yscale("log")
    ax.set_ylabel(r"$|\xi_e|$ (rad)")
    legend_outside(ax)
    ax3d = fig.add_subplot(2, 2, 4, projection="3d")
    ax3d.plot([0.0, 1.0], [0.0, 1.0], [0.0, 1.0], color=BASE_AXIS_COLORS[0])
    _label_3d(ax3d)
    lay_out(fig)
    fig.set_layout_engine(None)
    fig.savefig(io.BytesIO(), format="png", dpi=DPI)
    _pyplot().close(fig)
