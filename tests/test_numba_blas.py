"""numba's BLAS without the rest of scipy.linalg (`drake_aerial.numba_blas`): loaded alone,
numba's compiled matrix product calls it and computes what numpy does, scipy.linalg is
not imported on the way, and a later import of scipy.linalg takes the same module; the
commands' start loads it so."""

import subprocess
import sys
import textwrap


def _run(code: str) -> str:
    done = subprocess.run([sys.executable, "-c", textwrap.dedent(code)],
                          capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    return done.stdout


def test_numba_multiplies_through_the_module_loaded_alone_and_scipy_linalg_takes_it_later():
    out = _run("""
        import sys
        import numpy as np
        from numba import njit
        from drake_aerial.numba_blas import NAME, load_cython_blas

        assert load_cython_blas()
        assert not load_cython_blas()          # once
        loaded = sys.modules[NAME]
        assert "scipy.linalg" not in sys.modules
        assert "dgemm" in loaded.__pyx_capi__

        @njit
        def product(a, b):
            return a @ b                       # numba's BLAS call (dgemm)

        rng = np.random.default_rng(3)
        # Small integers: every partial sum is exact, so any order of the sums agrees.
        a = rng.integers(-9, 10, (7, 5)).astype(float)
        b = rng.integers(-9, 10, (5, 6)).astype(float)
        exact = np.array([[sum(a[i, k] * b[k, j] for k in range(5)) for j in range(6)]
                          for i in range(7)])
        assert np.array_equal(product(a, b), exact)
        assert "scipy.linalg" not in sys.modules   # numba found the module loaded

        import scipy.linalg
        assert scipy.linalg.cython_blas is loaded
        assert np.array_equal(scipy.linalg.blas.dgemm(1.0, a, b), exact)
        print("ok")
    """)
    assert out.split() == ["ok"]


def test_nothing_is_loaded_again_once_scipy_linalg_is_imported():
    out = _run("""
        import sys
        import scipy.linalg
        from drake_aerial.numba_blas import NAME, load_cython_blas
        module = sys.modules[NAME]
        assert not load_cython_blas()
        assert sys.modules[NAME] is module
        print("ok")
    """)
    assert out.split() == ["ok"]


def test_a_command_readies_numba_without_scipy_linalg():
    out = _run("""
        import sys
        from drake_aerial.warmup import compile_notice
        with compile_notice("simulate"):
            from drake_aerial.simulation.divergence_kernel import state_within_bounds
            import numpy as np
            # A cached kernel's first call readies numba's CPU target (its BLAS check).
            state_within_bounds(np.zeros(3), np.zeros(3), 1.0, 1.0)
        print("scipy.linalg" in sys.modules, "scipy.linalg.cython_blas" in sys.modules)
    """)
    assert out.split() == ["False", "True"]
