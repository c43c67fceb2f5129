"""A force task on a surface: the scenario's ``force_task:`` section (ForceTaskConfig),
the desired normal force profile and the end-effector pose reference of its phases.

Phases (times in s, strictly increasing after 0):

    approach  [0, approach_end]           the tool moves from start_position to
                                          contact_position (on the surface), no force;
    press     [approach_end, press_end]   held at contact_position, the desired normal
                                          force ramps from 0 to desired_force over
                                          force_ramp (C^4 smoothstep), then holds;
    slide     [press_end, slide_end]      the reference slides by `slide` (a vector in
                                          the surface) at desired_force;
    retreat   [slide_end, retreat_end]    the force ramps down over force_ramp, then the
                                          tool backs off by `standoff` along the normal.

The pose reference is a WaypointTrajectory through these points (C^4, at rest at each),
with a constant attitude ``rpy``; the normal force loop (`force_admittance`) offsets its
position along -normal. ``press_window`` is where the force is tracked (metrics).

(No `from __future__ import annotations`: Drake's yaml_load_typed reads field types at run
time.)
"""

import typing
from dataclasses import dataclass, field

import numpy as np

from drake_aerial.planning.trajectories import WaypointTrajectory
from drake_aerial.validation import BadInputError, Choice, check_fields


class ForceSource(Choice):
    """What the force loop reads as the contact force (ForceTaskConfig.force_source)."""
    #: The wrist sensor (environment.sensor).
    SENSOR = "sensor"
    #: The momentum observer's estimate of the external force on the COM.
    OBSERVER = "observer"


#: The force sources' YAML spellings.
FORCE_SOURCES = tuple(source.value for source in ForceSource)

#: The C^4 smoothstep s(x) on [0, 1]: s(0) = 0, s(1) = 1, derivatives 1..4 zero at both.
_SMOOTHSTEP = np.polynomial.Polynomial([0, 0, 0, 0, 0, 126, -420, 540, -315, 70])
_SMOOTHSTEP_DERIVATIVES = [_SMOOTHSTEP.deriv(k) for k in range(5)]


def _smoothstep_derivatives(x: float, length: float) -> np.ndarray:
    """d^k/dt^k s((t - t0) / length), k = 0..4, at x = (t - t0) / length (held at 0 and 1
    outside [0, 1])."""
    if x <= 0.0:
        return np.zeros(5)
    if x >= 1.0:
        return np.array([1.0, 0.0, 0.0, 0.0, 0.0])
    return np.array([p(x) / length**k for k, p in enumerate(_SMOOTHSTEP_DERIVATIVES)])


@dataclass
class ForceTaskConfig:
    # Outward unit normal of the surface, world frame (from the surface toward the tool);
    # normalized when read. The sensed normal force is <normal, F> (F: force of the
    # environment on the tool), the reference is offset along -normal.
    normal: list[float] = field(default_factory=lambda: [-1.0, 0.0, 0.0])
    # Desired normal force during press and slide (N), >= 0.
    desired_force: float = 2.0
    # Length of the force's ramps up (at approach_end) and down (at slide_end) (s).
    force_ramp: float = 0.5
    # End times of the phases (s).
    approach_end: float = 2.0
    press_end: float = 3.5
    slide_end: float = 7.5
    retreat_end: float = 9.0
    # End-effector positions p_WE (m): at t = 0, and on the surface (the press).
    start_position: list[float] = field(default_factory=lambda: [1.3, 0.0, -0.1])
    contact_position: list[float] = field(default_factory=lambda: [1.4, 0.0, -0.1])
    # Displacement of the slide (m), in the surface (orthogonal to normal).
    slide: list[float] = field(default_factory=lambda: [0.0, 0.2, 0.0])
    # Distance the tool backs off along the normal in the retreat (m).
    standoff: float = 0.1
    # End-effector attitude, roll-pitch-yaw (rad), held over the task.
    rpy: list[float] = field(default_factory=lambda: [0.0, 0.0, 0.0])
    # False: track the scenario's own `trajectory` and only add the normal force loop
    # (the force profile still follows the phase times).
    pose_from_phases: bool = True
    # The loop's filter delta = gain / (s (time_constant s + 1)^4) e_F: gain (m/(N s))
    # and time constant (s) of each of the four lags.
    gain: float = 0.02
    time_constant: float = 0.03
    # Bound of the integral's offset (m): at a tick where it is beyond and the force
    # error pushes it further (contact lost), the error is held at 0 instead (conditional
    # integration: delta stays C^4).
    max_offset: float = 0.1
    # Normal force below which the tool counts as out of contact (N).
    contact_threshold: float = 0.05
    # The contact's stiffness as the loop takes it (N/m): the reference is pushed
    # f_d(t) / contact_stiffness into the surface ahead of the integral (the desired
    # force's feed-forward, C^4 as f_d); null (the default): no feed-forward (0, its
    # former spelling, still reads so).
    contact_stiffness: typing.Optional[float] = None
    # What the loop reads as the force of the environment on the tool (a ForceSource,
    # written as its value): "sensor" the wrist sensor (environment.sensor), "observer"
    # the momentum observer's estimate of the external force on the COM (block
    # wrench_observer, compensation.time_constant and force_limit), which also holds
    # every external force the controller's model does not explain (the disturbance, the
    # model's mass error): no sensor at the wrist.
    force_source: str = ForceSource.SENSOR

    def validate(self) -> "ForceTaskConfig":
        """Raises BadInputError naming the first bad field. The phases may run past the
        run's end (a shorter run stops mid-task)."""
        check_fields(self, "force_task.")
        for name in ("normal", "start_position", "contact_position", "slide", "rpy"):
            if len(getattr(self, name)) != 3:
                raise BadInputError(f"force_task.{name}={getattr(self, name)!r} must be a "
                                    "3-vector")
        normal = np.asarray(self.normal, float)
        if not np.linalg.norm(normal) > 1e-9:
            raise BadInputError(f"force_task.normal={self.normal!r} must be nonzero")
        n = self.unit_normal()
        if abs(float(np.dot(n, self.slide))) > 1e-9 * max(1.0, np.linalg.norm(self.slide)):
            raise BadInputError(f"force_task.slide={self.slide!r} must lie in the surface "
                                f"(orthogonal to normal={self.normal!r})")
        if not self.desired_force >= 0:
            raise BadInputError(f"force_task.desired_force={self.desired_force!r} must be "
                                ">= 0")
        for name in ("force_ramp", "gain", "time_constant", "contact_threshold",
                     "max_offset"):
            if not getattr(self, name) > 0:
                raise BadInputError(f"force_task.{name}={getattr(self, name)!r} must be "
                                    "positive")
        if self.contact_stiffness == 0:  # the former spelling of no feed-forward
            self.contact_stiffness = None
        if self.contact_stiffness is not None and not self.contact_stiffness > 0:
            raise BadInputError(f"force_task.contact_stiffness={self.contact_stiffness!r} "
                                "must be positive (null: no feed-forward)")
        self.force_source = ForceSource.read("force_task.force_source", self.force_source)
        if not self.standoff >= 0:
            raise BadInputError(f"force_task.standoff={self.standoff!r} must be >= 0")
        times = [("approach_end", self.approach_end), ("press_end", self.press_end),
                 ("slide_end", self.slide_end), ("retreat_end", self.retreat_end)]
        previous_name, previous = "0", 0.0
        for name, value in times:
            if not value > previous:
                raise BadInputError(f"force_task.{name}={value!r} must be after "
                                    f"{previous_name} ({previous!r} s)")
            previous_name, previous = f"force_task.{name}", value
        if not self.press_end - self.approach_end >= self.force_ramp:
            raise BadInputError(f"force_task.force_ramp={self.force_ramp!r} must fit in the "
                                f"press (press_end - approach_end = "
                                f"{self.press_end - self.approach_end!r} s)")
        if not self.retreat_end - self.slide_end > self.force_ramp:
            raise BadInputError(f"force_task.force_ramp={self.force_ramp!r} must be shorter "
                                f"than the retreat (retreat_end - slide_end = "
                                f"{self.retreat_end - self.slide_end!r} s)")
        return self

    def unit_normal(self) -> np.ndarray:
        normal = np.asarray(self.normal, float)
        return normal / np.linalg.norm(normal)

    def desired_force_derivatives(self, t: float) -> np.ndarray:
        """f_d(t) and its derivatives 1..4 (N, N/s, ...): 0, ramped up at approach_end,
        held, ramped down at slide_end (C^4 smoothsteps)."""
        ramp = self.force_ramp
        up = _smoothstep_derivatives((t - self.approach_end) / ramp, ramp)
        down = _smoothstep_derivatives((t - self.slide_end) / ramp, ramp)
        return self.desired_force * (up - down)

    def desired_normal_force(self, t: float) -> float:
        """f_d(t) (N)."""
        return float(self.desired_force_derivatives(t)[0])

    def feedforward_depth_derivatives(self, t: float) -> np.ndarray:
        """f_d(t) / contact_stiffness and its derivatives 1..4 (m, m/s, ...): how far the
        reference is pushed into the surface ahead of the loop's integral."""
        if not self.contact_stiffness:  # None (0: not yet validated)
            return np.zeros(5)
        return self.desired_force_derivatives(t) / self.contact_stiffness

    @property
    def press_window(self) -> tuple[float, float]:
        """(start, end) of the press and slide at the full desired force (after the
        ramp up, until the ramp down): where the force tracking is measured."""
        return self.approach_end + self.force_ramp, self.slide_end

    def pose_trajectory(self) -> WaypointTrajectory:
        """The phases' end-effector pose reference (before the force loop's offset)."""
        start = np.asarray(self.start_position, float)
        contact = np.asarray(self.contact_position, float)
        slid = contact + np.asarray(self.slide, float)
        away = slid + self.standoff * self.unit_normal()
        off = self.slide_end + self.force_ramp
        times = [0.0, self.approach_end, self.press_end, self.slide_end, off,
                 self.retreat_end]
        positions = [start, contact, contact, slid, slid, away]
        return WaypointTrajectory(times=times, positions=[p.tolist() for p in positions],
                                  rpy=[list(map(float, self.rpy))] * len(times))

    def reference_position(self, t: float) -> np.ndarray:
        """The phases' position reference p_WE,d(t) (m), without the force loop."""
        _, p = self.pose_trajectory().pose(t, 0)
        return np.asarray(p.value, float)


__all__ = ["FORCE_SOURCES", "ForceSource", "ForceTaskConfig"]
