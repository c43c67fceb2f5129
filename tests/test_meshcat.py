"""Geometry and Meshcat: the visuals change no dynamics, the visualizer changes no run,
and the HTML replay renders in a real browser (headless Chromium)."""

import json
import os
import re
import shutil
import subprocess
import sys
import tempfile

import numpy as np
import pytest
from pydrake.geometry import Role
from pydrake.multibody.parsing import Parser
from pydrake.multibody.plant import MultibodyPlant

from drake_aerial.model import sdf
from drake_aerial.scenario import load_scenario
from drake_aerial.loop import plant as plant_step
from drake_aerial.simulation.diagram import build_diagram
from drake_aerial.simulation.outputs import metrics, time_series
from drake_aerial.simulation.run import simulate
from drake_aerial.visualization.scene import SEGMENT_PERIOD, start_meshcat

SHORT = "{duration: 0.4, metrics_window_start: 0.2}"
VARYING = ("wall_time_s", "realtime_factor")


def _numbers(values: dict) -> np.ndarray:
    """Every number of a metrics dict, flattened in key order."""
    flat = []

    def walk(value):
        if isinstance(value, dict):
            for key in sorted(value):
                walk(value[key])
        elif isinstance(value, (list, tuple)):
            for item in value:
                walk(item)
        elif isinstance(value, (bool, int, float)):
            flat.append(float(value))
    walk({k: v for k, v in values.items() if k not in VARYING})
    return np.array(flat)


def _plant_without_geometry(builder, parameters, *, url=None, model_file=None,
                            environment=None, platform=None, contact=False, additions=()):
    """The plant as built before it had geometry: a plain MultibodyPlant of the model with
    every <visual> removed, and no SceneGraph (and no environment, no platform)."""
    assert (environment is None or not environment.enabled) and platform is None
    assert not contact and not additions
    plant = MultibodyPlant(0.0)
    text = re.sub(r"\s*<visual .*?</visual>", "", sdf.to_sdf(parameters), flags=re.S)
    assert "<visual" not in text and "<inertial>" in text
    Parser(plant).AddModelsFromString(text, "sdf")
    plant.mutable_gravity_field().set_gravity_vector([0.0, 0.0, -parameters.gravity])
    plant.Finalize()
    return builder.AddNamedSystem("plant", plant), None


def _run(scenario, **kwargs):
    closed_loop = build_diagram(scenario, **kwargs)
    result = simulate(scenario, closed_loop=closed_loop)
    return closed_loop, result, metrics(result, time_series(result))


def test_geometry_and_visualizer_change_nothing(monkeypatch):
    scenario = load_scenario(scenario_text=SHORT)
    with_geometry, result, values = _run(scenario)
    inspector = with_geometry.scene_graph.model_inspector()
    n = with_geometry.parameters.n
    # base box, n link cylinders, the end-effector triad's three axes
    assert inspector.NumGeometriesWithRole(Role.kIllustration) == 1 + n + 3
    assert inspector.NumGeometriesWithRole(Role.kProximity) == 0
    with monkeypatch.context() as patch:
        patch.setattr(plant_step, "add_plant_with_scene_graph", _plant_without_geometry)
        bare, bare_result, bare_values = _run(scenario)
    assert bare.scene_graph is None
    np.testing.assert_allclose(_numbers(values), _numbers(bare_values), rtol=1e-12, atol=0)
    np.testing.assert_allclose(result.logs["plant_state"][1],
                               bare_result.logs["plant_state"][1], rtol=1e-12, atol=1e-14)
    assert values["ee_position_error_rms_m"] > 0.01  # a run that moved, not a trivial match
    # Meshcat's events fall on control ticks: drawing the run leaves it as it was.
    drawn, drawn_result, drawn_values = _run(scenario, meshcat=start_meshcat())
    np.testing.assert_allclose(_numbers(drawn_values), _numbers(values), rtol=1e-12, atol=0)
    # The flown path is the plant's end effector: at the times both it and the logs have.
    paths = drawn.visualization.paths
    drawn.visualization.finish_recording(drawn_result.sim_time)
    assert paths._segments == int(np.ceil(scenario.duration / SEGMENT_PERIOD - 1e-9))
    series = time_series(drawn_result)
    flown = dict(paths.flown)
    for t in (0.0, 0.25):
        k = int(np.argmin(np.abs(series["t"] - t)))
        np.testing.assert_allclose(flown[t], series["p_WE"][k], atol=1e-12)
    assert np.linalg.norm(flown[0.25] - flown[0.0]) > 0.05


def _chromium() -> str | None:
    return shutil.which("chromium") or shutil.which("chromium-browser")


def _screenshot(html_path, png_path, chromium: str) -> np.ndarray:
    """Headless Chromium's screenshot of a local HTML file, as an (H, W, 3) int array."""
    from PIL import Image
    with tempfile.TemporaryDirectory() as profile:
        subprocess.run(
            [chromium, "--headless", "--no-sandbox", "--disable-gpu", "--use-gl=swiftshader",
             "--enable-unsafe-swiftshader", "--disable-background-networking",
             "--disable-component-update", "--disable-sync", "--no-first-run",
             f"--user-data-dir={profile}", "--virtual-time-budget=5000",
             f"--screenshot={png_path}", "--window-size=800,600",
             f"file://{html_path}"], capture_output=True, timeout=120, check=True)
    return np.asarray(Image.open(png_path).convert("RGB")).astype(int)


def _colour_counts(image: np.ndarray) -> dict:
    """Pixels of the robot's colours (drake_aerial.model.sdf) and of the drawn paths."""
    r, g, b = image[..., 0], image[..., 1], image[..., 2]
    return {
        "base (translucent blue)": int(((b - r > 60) & (b - g > 40)).sum()),
        "link 1 (red)": int(((r - g > 80) & (r - b > 60)).sum()),
        "reference path (magenta)": int(((r - g > 80) & (b - g > 80)).sum()),
    }


@pytest.mark.skipif(_chromium() is None and os.environ.get("CI") != "true",
                    reason="Chromium is not installed (apt-get install chromium); CI has it")
def test_html_replay_renders_in_chromium(tmp_path):
    chromium = _chromium()
    assert chromium is not None, "CI must have Chromium: .ci/run installs it"
    html = tmp_path / "replay.html"
    run = subprocess.run(
        [sys.executable, "-m", "drake_aerial.cli", "simulate", "--out", str(tmp_path / "out"),
         "--meshcat_html", str(html), "--scenario_text", "{duration: 0.3}"],
        capture_output=True, text=True, timeout=600)
    assert run.returncode == 0, run.stderr
    assert json.loads((tmp_path / "out" / "metrics.json").read_text())["sim_time_s"] == 0.3
    assert html.read_text()[:15].lower() == "<!doctype html>"
    counts = _colour_counts(_screenshot(html, tmp_path / "replay.png", chromium))
    # A negative control: Meshcat's empty scene (background and grid; the world axes hidden
    # as the replay hides them) in the same browser.
    meshcat = start_meshcat()
    meshcat.SetProperty("/Axes", "visible", False)
    empty = tmp_path / "empty.html"
    empty.write_text(meshcat.StaticHtml())
    empty_counts = _colour_counts(_screenshot(empty, tmp_path / "empty.png", chromium))
    minimum = {"base (translucent blue)": 1000, "link 1 (red)": 20,
               "reference path (magenta)": 30}
    for name, count in counts.items():
        assert count >= minimum[name], (name, counts)
        assert empty_counts[name] < minimum[name] / 4, (name, empty_counts)
