"""Joint stops: a spring-damper pushing a joint back inside its limits (pure math).

A continuous MultibodyPlant ignores joint limits. With a ``joint_stops`` section the run
applies, beyond a limit, the generalized force

    tau = -stiffness (r - limit) - damping rdot,

never pulling the joint further out (0 where it would), and nothing inside the limits:
a stop like Drake's discrete-plant limits, as a penalty on the continuous plant. Off by
default (the shipped runs do not have it): the scenario's joint_stops is null.
"""

import math
from dataclasses import dataclass

import numpy as np

from drake_aerial.validation import BadInputError


@dataclass
class JointStopConfig:
    # The former spelling of the section's presence, still read: false is
    # joint_stops: null (no stops). The stops act at every joint with finite limits (a
    # model file's).
    enabled: bool = True
    # The stop's spring (N m/rad) and damper (N m s/rad). The defaults hold a joint the
    # paper's controller drives against a stop within 0.02 rad (tests/test_joint_stops.py);
    # with the paper's link 2 (0.0016 kg m^2 about its joint) they make a stop of 350 rad/s,
    # damped 0.9 of critical, which the shipped fixed-step RK3 (1/1024 s) integrates.
    stiffness: float = 200.0
    damping: float = 1.0

    def validate(self) -> "JointStopConfig":
        for name in ("stiffness", "damping"):
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value >= 0):
                raise BadInputError(f"joint_stops.{name}={value!r} must be a finite number "
                                    ">= 0")
        return self


def stop_torques(r, rdot, lower, upper, stiffness: float, damping: float) -> np.ndarray:
    """The stops' generalized forces on joints at angles ``r`` and rates ``rdot`` with
    limits ``lower``, ``upper`` (arrays; +-inf: no stop)."""
    r, rdot = np.asarray(r, float), np.asarray(rdot, float)
    lower, upper = np.asarray(lower, float), np.asarray(upper, float)
    tau = np.zeros_like(r)
    above, below = r > upper, r < lower
    tau[above] = np.minimum(-stiffness * (r[above] - upper[above]) - damping * rdot[above],
                            0.0)
    tau[below] = np.maximum(-stiffness * (r[below] - lower[below]) - damping * rdot[below],
                            0.0)
    return tau
