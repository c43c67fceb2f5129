"""Controller-model uncertainty: every mass and principal moment of inertia scaled by a
factor (a body with products of inertia about its unchanged principal axes)."""

from dataclasses import dataclass, field

import numpy as np

from drake_aerial.model.inertia import physical, principal_axes
from drake_aerial.model.layouts import inertial_factors_layout
from drake_aerial.model.parameters import AerialManipulatorParameters
from drake_aerial.validation import BadInputError

#: Redraws allowed per body before giving up on a physical inertia.
MAX_REDRAWS = 1000


@dataclass
class UncertaintyConfig:
    # The former spelling of the section's presence, still read: false is
    # uncertainty: null (the controller's model exact).
    enabled: bool = True
    # Each factor is drawn uniformly from [1 - range, 1 + range] (the paper's 20 %).
    range: float = 0.2
    # Explicit factors, body by body (base, then links): (mass, Ixx, Iyy, Izz). When
    # empty they are drawn from the scenario's random_seed. For a body with products of
    # inertia the three scale its principal moments, about the principal axes nearest to
    # x, y, z, the axes left unchanged.
    factors: list[float] = field(default_factory=list)

    def validate(self, n: int) -> "UncertaintyConfig":
        if not (0 <= self.range < 1):
            raise BadInputError(f"uncertainty.range={self.range!r} must be in [0, 1)")
        size = inertial_factors_layout(n).size
        if self.factors and (len(self.factors) != size or min(self.factors) <= 0):
            raise BadInputError(f"uncertainty.factors needs 4 (n + 1) = {size} "
                                f"positive entries, got {self.factors!r}")
        return self


def inertial_factors(config: UncertaintyConfig | None,
                     parameters: AerialManipulatorParameters, seed: int) -> list[float]:
    """The factors a run uses: explicit, all ones without uncertainty (None), else drawn
    from ``seed``.

    Independent factors on the three principal moments of a slender link can break the
    triangle inequality (no physical body has such moments); such a body's inertia
    factors are redrawn from the same stream, so the draw stays a function of the seed.
    """
    n = parameters.n
    if config is None or not config.enabled:
        return [1.0] * inertial_factors_layout(n).size
    config.validate(n)
    if config.factors:
        return [float(f) for f in config.factors]
    rng = np.random.default_rng(seed)
    low, high = 1.0 - config.range, 1.0 + config.range
    factors = []
    for body in [parameters.base] + list(parameters.links):
        principal, _ = principal_axes(body.inertia, body.inertia_products)
        factors.append(float(rng.uniform(low, high)))
        for _ in range(MAX_REDRAWS):
            moments = rng.uniform(low, high, size=3)
            if physical(np.multiply(principal, moments)):
                break
        else:
            raise BadInputError("could not draw physical inertia factors")
        factors.extend(float(m) for m in moments)
    return factors
