"""The README's Python example runs as written and reproduces `simulate`'s metrics."""

import re
from pathlib import Path

import numpy as np

from drake_aerial.simulation.outputs import metrics, time_series
from drake_aerial.simulation.run import simulate

README = Path(__file__).resolve().parent.parent / "README.md"
TIMING = ("wall_time_s", "realtime_factor")


def python_blocks() -> list[str]:
    return re.findall(r"```python\n(.*?)```", README.read_text(), flags=re.S)


def test_the_readme_example_reproduces_simulate(tmp_path, monkeypatch, capsys):
    (block,) = python_blocks()
    monkeypatch.chdir(tmp_path)
    namespace = {}
    exec(compile(block, "README.md", "exec"), namespace)
    assert "EE position error RMS" in capsys.readouterr().out
    assert (tmp_path / "closed_loop.dot").read_text().startswith("digraph")
    example = namespace["values"]
    result = simulate(namespace["scenario"])
    reference = metrics(result, time_series(result))
    for key in TIMING:
        example.pop(key), reference.pop(key)
    assert example == reference
    np.testing.assert_array_equal(namespace["log"].data().T, result.logs["plant_state"][1])
