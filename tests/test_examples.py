"""examples/: the notebook is stored without outputs and runs top to bottom in a kernel of
this Python (so of this tree's drake_aerial, through the inherited PYTHONPATH), producing
its graph, its summary, its plot and its inline Meshcat replay; the scripts run with a
short duration."""

import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import drake_aerial

EXAMPLES = Path(__file__).resolve().parent.parent / "examples"
NOTEBOOK = EXAMPLES / "paper_closed_loop.ipynb"


def _notebook_module(name: str):
    """nbformat / nbclient: in the test extra; CI installs it, so there they must import."""
    if os.environ.get("CI"):
        return __import__(name)
    return pytest.importorskip(name, reason="pip install -e '.[test]' (nbclient, nbformat, "
                                            "ipykernel)")


def _code_cells(notebook) -> list:
    return [cell for cell in notebook.cells if cell.cell_type == "code"]


def test_the_notebook_is_stored_without_outputs():
    nbformat = _notebook_module("nbformat")
    notebook = nbformat.read(NOTEBOOK, as_version=4)
    nbformat.validate(notebook)
    for cell in _code_cells(notebook):
        assert cell.outputs == [] and cell.execution_count is None, cell.source[:60]


def _this_python_s_kernel(folder: Path):
    """A KernelManager whose kernel is `sys.executable -m ipykernel_launcher`, whatever
    kernels the user has registered."""
    from ipykernel.kernelspec import write_kernel_spec
    from jupyter_client import KernelManager
    from jupyter_client.kernelspec import KernelSpecManager
    write_kernel_spec(folder / "drake_aerial_test")
    specs = KernelSpecManager(kernel_dirs=[str(folder)], ensure_native_kernel=False)
    return KernelManager(kernel_name="drake_aerial_test", kernel_spec_manager=specs)


def _cell(notebook, text: str):
    (cell,) = [cell for cell in _code_cells(notebook) if text in cell.source]
    return cell


def _outputs(cell, mime: str) -> list[str]:
    found = []
    for output in cell.outputs:
        if output.output_type == "stream" and output.name == "stdout" \
                and mime == "text/plain":
            found.append(output.text)
        elif output.output_type in ("display_data", "execute_result") and mime in output.data:
            found.append(output.data[mime])
    return found


def test_the_notebook_runs_and_shows_its_graph_errors_and_replay(tmp_path):
    nbformat, nbclient = _notebook_module("nbformat"), _notebook_module("nbclient")
    _notebook_module("ipykernel")
    notebook = nbformat.read(NOTEBOOK, as_version=4)
    # Which Python and which drake_aerial the kernel ran.
    notebook.cells.append(nbformat.v4.new_code_cell(
        "import sys, drake_aerial\nprint(sys.executable)\nprint(drake_aerial.__file__)"))
    (tmp_path / "kernels").mkdir()
    # The outputs (the replay is 2.4 MB of HTML) may trail a cell's reply on a loaded
    # machine; nbclient's default drops them silently after 4 s.
    client = nbclient.NotebookClient(
        notebook, km=_this_python_s_kernel(tmp_path / "kernels"), timeout=600,
        startup_timeout=300, iopub_timeout=120, raise_on_iopub_timeout=True,
        resources={"metadata": {"path": str(tmp_path / "run")}})  # the kernel's cwd
    (tmp_path / "run").mkdir()
    client.execute()  # raises CellExecutionError when a cell raises

    executable, package = "".join(_outputs(notebook.cells[-1], "text/plain")).split()
    assert Path(executable) == Path(sys.executable)
    assert Path(package) == Path(drake_aerial.__file__)

    graph = _cell(notebook, "diagram_dot(")
    svg, text = _outputs(graph, "image/svg+xml"), "".join(_outputs(graph, "text/plain"))
    assert (svg and "<svg" in svg[0]) or "digraph" in text
    assert "flatness_inverse" in (svg[0] if svg else text)

    summary = "".join(_outputs(_cell(notebook, "summary_table("), "text/plain"))
    assert "EE position error RMS (window)" in summary and "diverged" in summary
    assert "sim / wall time                 3 s" in summary  # the whole run

    assert _outputs(_cell(notebook, "plt.subplots("), "image/png")

    (html,) = _outputs(_cell(notebook, "write_replay("), "text/html")
    assert html.startswith('<div><iframe srcdoc="') and "three" in html.lower()
    assert (tmp_path / "run" / "out" / "paper_closed_loop_replay.html").stat().st_size > 1e5


def _run_script(name: str, *args: str) -> str:
    completed = subprocess.run([sys.executable, str(EXAMPLES / name), *args],
                               capture_output=True, text=True, timeout=600)
    assert completed.returncode == 0, completed.stderr
    return completed.stdout


def test_simulate_paper_prints_the_metrics_of_a_short_run_and_writes_its_graph(tmp_path):
    graph = tmp_path / "loop.dot"
    out = _run_script("simulate_paper.py", "--duration", "1.0", "--graphviz", str(graph))
    assert "simulated 1 s of 'paper'; errors over [0.5, 1] s:" in out
    assert graph.read_text().startswith("digraph") and "flatness_inverse" in graph.read_text()
    assert "EE position error RMS (window)" in out and "diverged                        " \
        "False" in out


def test_drake_trajectory_tracks_its_piecewise_pose():
    out = _run_script("drake_trajectory.py", "--duration", "1.0")
    assert "tracked the PiecewisePose for 1 s (diverged: False)" in out
    assert "joint 2 at the end:" in out


def test_near_miss_offsets_writes_its_table_and_figure(tmp_path):
    """Two offsets, one seed, one law, a short hold: the variant files, the results, a
    table row per offset with the command that repeats it, and the figure."""
    import json
    out = tmp_path / "nm"
    _run_script("near_miss_offsets.py", "--out", str(out), "--offsets", "0", "3",
                "--seeds", "0", "--laws", "paper", "--duration", "0.5", "--hold_duration",
                "0.5", "--hold_axes", "x", "--hold_time_constants", "0.05")
    records = json.loads((out / "results.json").read_text())
    assert [(r["part"], r["offset_cm"]) for r in records] == [
        ("tracking", 0), ("tracking", 3), ("hold", 5)]
    assert [r["joint1_offset_m"] for r in records] == pytest.approx([0.0, 0.03, 0.05],
                                                                     abs=1e-15)
    table = (out / "table.md").read_text()
    for d in ("0", "3"):
        assert (f"near_miss_offsets.py --out near_miss --parts tracking --offsets {d} "
                "--seeds 0 --laws paper`") in table
    assert "--parts hold --hold_axes x --hold_offset 5 --hold_time_constants 0.05`" in table
    assert (out / "near_miss_offsets.png").stat().st_size > 1e4
    assert (out / "paper_arm_z3cm.urdf").is_file() and (out / "paper_arm_x5cm.urdf").is_file()


def test_wrench_envelope_reports_the_window_outside_a_platform_s_envelope():
    out = _run_script("wrench_envelope.py", "--scenario_name", "paper", "--duration", "1.0",
                      "--thrust_scales", "1", "1000")
    rows = [line for line in out.splitlines() if line.startswith("| 0 |")]
    assert len(rows) == 2, out
    for row in rows:
        fractions = [float(cell.strip(" %")) for cell in row.split("|")[3:7]]
        assert all(0.0 <= f <= 100.0 for f in fractions), row


def test_wrench_envelope_tells_made_wrenches_from_impossible_ones():
    """Wrenches made by admissible thrusts (B f, f within the bounds) are inside; one whose
    force along z1_perp exceeds what every rotor at thrust_max makes along it is not."""
    sys.path.insert(0, str(EXAMPLES))
    try:
        import wrench_envelope
    finally:
        sys.path.remove(str(EXAMPLES))
    from drake_aerial.model.rotors import allocation_matrix
    from drake_aerial.scenario import load_scenario, resolve
    run = resolve(load_scenario(scenario_name="paper_rotors"))
    B = allocation_matrix(run.platform, run.parameters.z1, run.parameters.z1_perp)
    f_min, f_max = (np.asarray(b, float) for b in run.platform.thrust_bounds())
    rng = np.random.default_rng(0)
    made = (B @ rng.uniform(f_min, f_max, size=(20, f_min.size)).T).T
    assert wrench_envelope.envelope_rows(made, B, f_min, f_max, [1.0])[0]["as_asked"] == 0.0
    most_upward = float(np.sum(np.maximum(B[1], 0.0) * f_max))
    beyond = np.array([[0.0, 1.01 * most_upward, 0.0, 0.0, 0.0]])
    rows = wrench_envelope.envelope_rows(beyond, B, f_min, f_max, [1.0, 2.0])
    assert rows[0]["as_asked"] == 1.0 and rows[1]["as_asked"] == 0.0
