"""scipy's BLAS for numba, without the rest of scipy.linalg.

numba readies its CPU target once per process, before it loads the first kernel from its
cache; on the way it checks that a BLAS is there by importing
``scipy.linalg.cython_blas`` (the BLAS functions its compiled ``np.dot`` and ``@`` call
through), which imports the whole of ``scipy.linalg`` first: 0.15 s of a command's start,
for one extension module that needs none of it. `load_cython_blas` loads that module on
its own, under its own name, before numba looks for it; numba then finds it imported and
the kernels call the same functions. A later ``import scipy.linalg`` runs as usual and
takes this same module as its ``cython_blas`` attribute (`_Bind`), as if it had imported
it itself.
"""

from __future__ import annotations

import importlib.abc
import importlib.machinery
import importlib.util
import os
import sys

NAME = "scipy.linalg.cython_blas"
PACKAGE, _, ATTRIBUTE = NAME.rpartition(".")


class _Bind(importlib.abc.MetaPathFinder):
    """On the import of scipy.linalg (found by the other finders, loaded by its own
    loader): the module loaded alone becomes its ``cython_blas``. Once only; it stays in
    ``sys.meta_path`` (another thread may be going through the list), finding nothing."""

    def __init__(self):
        self._done = False

    def find_spec(self, name, path=None, target=None):
        if self._done or name != PACKAGE:
            return None
        self._done = True  # (the finders below find scipy.linalg's spec)
        spec = importlib.util.find_spec(name)
        if spec is None or spec.loader is None:
            return spec
        loader_exec = spec.loader.exec_module

        def exec_module(module):
            setattr(module, ATTRIBUTE, sys.modules[NAME])  # (what its import sees too)
            loader_exec(module)

        spec.loader.exec_module = exec_module
        return spec


def load_cython_blas() -> bool:
    """Loads ``scipy.linalg.cython_blas`` alone unless it is imported already (with
    ``scipy.linalg``, or by an earlier call); returns whether this call loaded it. Without
    scipy, or where the module's file is not found beside ``scipy.linalg``'s or does not
    load, nothing: numba then imports as it would."""
    if NAME in sys.modules or "scipy.linalg" in sys.modules:
        return False
    try:
        import scipy
    except ImportError:
        return False
    folder = os.path.join(os.path.dirname(scipy.__file__), "linalg")
    for suffix in importlib.machinery.EXTENSION_SUFFIXES:
        path = os.path.join(folder, "cython_blas" + suffix)
        if os.path.isfile(path):
            break
    else:
        return False
    spec = importlib.util.spec_from_file_location(NAME, path)
    module = importlib.util.module_from_spec(spec)
    sys.modules[NAME] = module
    try:
        spec.loader.exec_module(module)
    except Exception:  # noqa: BLE001 - numba's own import then says what is wrong
        del sys.modules[NAME]
        return False
    sys.meta_path.insert(0, _Bind())
    return True
