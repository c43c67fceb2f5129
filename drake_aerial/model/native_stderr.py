"""What the C++ libraries under Drake's parser print straight to the process's stderr
while they read a model file's meshes (VTK, for one, prints an error of three lines that
quotes the file it could not read), held back: such a line may quote a file the user
pointed at, and it is not one of ours.

The descriptor 2 is pointed at a temporary file for the block; afterwards what was
written there is dropped (when the block fails, its error says what went wrong) or
counted in one warning line that quotes none of it.
"""

from __future__ import annotations

import contextlib
import logging
import os
import sys
import tempfile

_LOG = logging.getLogger(__name__)


@contextlib.contextmanager
def held_back(what: str):
    """Runs the block with the process's stderr (descriptor 2) held back; ``what``: the
    file read, as the warning names it."""
    sys.stderr.flush()
    with tempfile.TemporaryFile() as held:
        saved = os.dup(2)
        try:
            os.dup2(held.fileno(), 2)
            try:
                yield
            finally:
                sys.stderr.flush()
                os.dup2(saved, 2)
        finally:
            os.close(saved)
        held.seek(0)
        lines = held.read(1024 * 1024).count(b"\n")
    if lines:
        _LOG.warning("%s: a library Drake reads its meshes with printed %d line(s) (not "
                     "shown: they may quote the files)", what, lines)
