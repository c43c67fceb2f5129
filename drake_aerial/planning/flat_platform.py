"""What a plan asks of a flat platform: a multirotor whose thrusts are all parallel makes
no base force along z1 (model.rotors.flat_platform_report), while the flatness inverse
puts part of F_d - m g there (F0_z1, eq. (16)) whenever the net force leaves the plane
normal to the base's z1. One line names the largest |F0_z1| the plan needs, when, and the
tilt that fixes it."""

from __future__ import annotations

import math

import numpy as np

from drake_aerial.model.rotors import FLAT_LATERAL_RATIO, flat_platform_report

#: |F0_z1| below this (N) is round-off: the plan needs no sideways force.
SIDEWAYS_FORCE_TOLERANCE = 1e-9


def flat_platform_plan_line(plan, platform, z1, z1_perp) -> str | None:
    """One line for a plan (planning.plan.Plan) on a flat platform (a PlatformConfig
    whose thrust directions are all parallel): the plan's largest |F0_z1|, its time, and
    the alternate tilt of the rotors about z1 x z1_perp whose tangent is the plan's
    largest |F0_z1| / F0_z1perp (a tilted platform's lateral-to-normal force ratio is at
    most that tangent, so no smaller tilt can make the plan), in model.rotors's words.
    None when the platform is not flat or the plan needs no force along z1."""
    F0_z1, F0_z1perp, t = plan.column("F0_z1"), plan.column("F0_z1perp"), plan.column("t")
    peak = int(np.argmax(np.abs(F0_z1)))
    if not abs(F0_z1[peak]) > SIDEWAYS_FORCE_TOLERANCE:
        return None
    ratios = np.abs(F0_z1) / F0_z1perp   # F0_z1perp > 0 on a regular plan (eq. (16))
    steepest = int(np.argmax(ratios))
    ratio = float(ratios[steepest])
    report = flat_platform_report(platform, z1, z1_perp,
                                  lateral_ratio=max(ratio, FLAT_LATERAL_RATIO))
    if report is None:
        return None
    return (f"plan: the largest |F0_z1| is {abs(float(F0_z1[peak]))!r} N (F0_z1 = "
            f"{float(F0_z1[peak])!r} N at t = {float(t[peak])!r} s), a force along z1 a flat "
            f"platform cannot make; the largest |F0_z1| / F0_z1perp is {ratio:.4g} at "
            f"t = {float(t[steepest])!r} s, a tilt of at least "
            f"{math.degrees(math.atan(ratio)):.2f} deg; {report}")


__all__ = ["flat_platform_plan_line", "SIDEWAYS_FORCE_TOLERANCE"]
