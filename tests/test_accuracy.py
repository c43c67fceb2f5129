"""The shipped integrator settings against a high-accuracy reference run.

Every metric of ``metrics.json`` (wall time aside) from the scenario's own simulator
settings must match an error-controlled RK3 run at accuracy 1e-8 with the same seed: to
1e-4 relative (the EE RMS errors vary 2x from seed to seed and are quoted to 3 digits),
or, for metrics that are themselves at the integration-error level (the near-zero
tracking errors of ``paper_nominal``), to an absolute floor stated per case.
Counts and flags (jumps, divergence, seed, condition (28)) must be equal.

CI runs shortened horizons; ``DRAKE_AERIAL_SLOW_TESTS=1`` adds the full 10 s runs.
"""

import math
import os

import pytest

from drake_aerial.scenario import load_scenario
from drake_aerial.simulation.outputs import metrics, time_series
from drake_aerial.simulation.run import simulate

RTOL = 1e-4
REFERENCE_SCHEME, REFERENCE_ACCURACY = "runge_kutta3", 1e-8
NOT_COMPARED = {"wall_time_s", "realtime_factor"}
SLOW = pytest.mark.skipif(os.environ.get("DRAKE_AERIAL_SLOW_TESTS") != "1",
                          reason="full-length accuracy runs: set DRAKE_AERIAL_SLOW_TESTS=1")


def _leaves(tree, prefix=""):
    """{'a.b[0]': value} of every number and flag in nested dicts and lists."""
    if isinstance(tree, dict):
        out = {}
        for key, value in tree.items():
            if key not in NOT_COMPARED:
                out.update(_leaves(value, f"{prefix}{key}."))
        return out
    if isinstance(tree, (list, tuple)):
        out = {f"{prefix}len": len(tree)}
        for i, value in enumerate(tree):
            out.update(_leaves(value, f"{prefix}[{i}]."))
        return out
    return {prefix.rstrip("."): tree}


def _metrics(name: str, text: str, *, reference: bool) -> dict:
    scenario = load_scenario(scenario_name=name, scenario_text=text)
    if reference:
        scenario.simulator_config.integration_scheme = REFERENCE_SCHEME
        scenario.simulator_config.accuracy = REFERENCE_ACCURACY
        scenario.simulator_config.use_error_control = True
        scenario.simulator_config.max_step_size = 0.01
    result = simulate(scenario)
    return _leaves(metrics(result, time_series(result)))


def _compare(name: str, text: str, atol: float) -> None:
    fast = _metrics(name, text, reference=False)
    reference = _metrics(name, text, reference=True)
    assert fast.keys() == reference.keys()
    failures = []
    for key, expected in reference.items():
        actual = fast[key]
        if isinstance(expected, float) and not isinstance(expected, bool):
            if not math.isclose(actual, expected, rel_tol=RTOL, abs_tol=atol):
                failures.append(f"{key}: {actual!r} vs reference {expected!r} "
                                f"(relative {abs(actual - expected) / abs(expected):.2g})")
        elif actual != expected:
            failures.append(f"{key}: {actual!r} vs reference {expected!r}")
    assert not failures, "; ".join(failures)


def test_paper_matches_the_reference():
    _compare("paper", "{duration: 2.0, metrics_window_start: 1.0}", atol=0.0)


@SLOW
def test_paper_matches_the_reference_over_10_s():
    _compare("paper", "{}", atol=0.0)


#: paper_nominal's tracking errors are themselves at the integration-error level (1e-9 to
#: 1e-4 m): they are compared to 1e-4 relative or 2e-8 absolute (m, rad, N, N m), 2e-4 of
#: the 1e-4 convergence bound.
NOMINAL_ATOL = 2e-8


def test_paper_nominal_matches_the_reference():
    _compare("paper_nominal", "{duration: 0.25, metrics_window_start: 0.1}", atol=NOMINAL_ATOL)


@SLOW
def test_paper_nominal_matches_the_reference_over_10_s():
    _compare("paper_nominal", "{}", atol=NOMINAL_ATOL)
