"""Model files written as a hostile but honest user would (tests/test_hostile_*.py,
test_model_file_refusals.py, test_drake_assertions.py, test_input_bounds.py): the
shipped paper's model as URDF and SDFormat text to change, a scenario file beside them,
and the check every refusal is held to: exit 2 (or 1), one line, no traceback, nothing
written, within TIME_LIMIT_S, and no byte of a planted MARKER printed.

Output is read at the descriptors (pytest's ``capfd``), so that what a C++ library
prints straight to the process's stderr is seen too.
"""

from __future__ import annotations

import time
from pathlib import Path

from drake_aerial.cli import main
from drake_aerial.model.plant import MODELS_DIR

URDF = (MODELS_DIR / "paper_arm.urdf").read_text()
SDF = (MODELS_DIR / "paper.sdf").read_text()
FIELDS = "base_body: base, end_effector_frame: end_effector"
#: Planted in a file's contents: no part of it may be printed (compared without case;
#: its first part alone is what a cut or lower-cased quote would still hold).
MARKER = "zq8x_planted_secret"
MARKER_PART = "zq8x"
#: A refusal comes before any work: well within this, the command's start included.
TIME_LIMIT_S = 10.0
#: Joint 2's limit element in URDF (and its revolute joint), and in the SDFormat text.
URDF_LIMIT = '<limit lower="-1.5" upper="1.5" effort="10" velocity="10"/>'
SDF_LIMIT = "<limit><effort>1e6</effort></limit>"
JOINT2 = '<joint name="joint2" type="revolute">'


def replaced(old: str, new: str, text: str = URDF) -> str:
    """``text`` with its one ``old`` replaced."""
    assert text.count(old) == 1, old
    return text.replace(old, new)


#: Stands for the folder the files are written in (SDFormat includes by absolute path).
HERE = "@HERE@"


def sdf_including(name: str) -> str:
    """An SDFormat model file whose model is the file (or folder) ``name`` beside it,
    merged in."""
    return (f'<?xml version="1.0"?>\n<sdf version="1.9"><model name="m">'
            f'<include merge="true"><uri>file://{HERE}/{name}</uri></include></model>'
            '</sdf>\n')


def write(folder: Path, files: dict) -> None:
    """Writes {relative name: text or bytes} under ``folder`` (HERE: the folder)."""
    for name, content in files.items():
        path = folder / name
        path.parent.mkdir(parents=True, exist_ok=True)
        if isinstance(content, bytes):
            path.write_bytes(content.replace(HERE.encode(), str(folder).encode()))
        else:
            path.write_text(content.replace(HERE, str(folder)))


def scenario_file(folder: Path, model: str, *, fields: str = FIELDS, extra: str = "",
                  duration: float = 0.05) -> Path:
    """A scenarios file beside the model file, its scenario ``s`` naming it."""
    path = folder / "scenarios.yaml"
    path.write_text(f"s: {{duration: {duration}, metrics_window_start: 0.0, "
                    f"model_file: {{file: {model}, {fields}}}{extra}}}\n")
    return path


def simulate_argv(scenarios: Path, out: Path) -> list:
    return ["simulate", "--scenario_file", str(scenarios), "--scenario_name", "s",
            "--out", str(out)]


def _listing(folder: Path) -> set:
    return {str(path.relative_to(folder)) for path in folder.rglob("*")}


def refused(capfd, argv: list, folder: Path, *, status: int = 2,
            message: str | None = None) -> str:
    """Runs the command line in this process: it exits ``status`` within TIME_LIMIT_S
    with one line on stderr (holding ``message``), nothing on stdout, no traceback, no
    part of MARKER, and writes nothing under ``folder`` (an --out inside it, a staging
    folder beside one). Returns the line."""
    before = _listing(folder)
    start = time.monotonic()
    code = main(argv)
    elapsed = time.monotonic() - start
    captured = capfd.readouterr()
    lines = captured.err.strip().splitlines()
    assert code == status, captured.err
    assert len(lines) == 1, captured.err
    assert "Traceback" not in captured.err and not captured.out.strip(), captured
    assert MARKER_PART not in (captured.err + captured.out).lower(), lines[0]
    if message is not None:
        assert message in lines[0], lines[0]
    assert _listing(folder) == before
    assert elapsed < TIME_LIMIT_S, f"{elapsed:.1f} s"
    return lines[0]


def refused_urdf(tmp_path: Path, capfd, text: str, message: str) -> str:
    """``text`` as arm.urdf of a simulate command, refused with ``message`` (refused)."""
    write(tmp_path, {"arm.urdf": text})
    return refused(capfd, simulate_argv(scenario_file(tmp_path, "arm.urdf"), tmp_path / "out"),
                   tmp_path, message=message)
