"""The documentation runs as written: every Python block and every `drake-aerial` line of
README.md and docs/*.md is executed here, and a failing one fails the suite.

What a page may contain, and how it is run:

- ```python blocks run in page order, each in a fresh namespace, in a temporary working
  folder (they may write files there); those in CHECKS are also held to what their text
  claims (against `simulate`, against the same knots given as a scenario, ...).
- ```sh blocks: each line that starts with `drake-aerial` runs through
  `drake_aerial.cli.main` (what the `drake-aerial` script calls), in one temporary
  working folder per page, in page order (a later line may read what an earlier one
  wrote), and must return 0, or the code its trailing comment names (`# exit 3`). To
  keep the suite short the lines are shortened, as `shortened` does:
    * simulate, compare and sweep run SHORT_DURATION s of their scenario with the metrics
      window from 0 (merged into the line's --scenario_text), unless the line expects a
      non-zero code: such a line runs as written (its failure is what it shows);
    * sweep runs at most MAX_SAMPLES samples (--samples), the first MAX_SAMPLES seeds
      (--seeds), on one worker (--workers);
    * plan and diagram run as written.
  The other lines of sh blocks are `make TARGET` (the target must exist in the Makefile)
  and `.venv/bin/python benchmarks/SCRIPT ...` or `.venv/bin/python examples/SCRIPT ...`
  (the script must exist; timing is the benchmarks' job, never the suite's, and the
  examples run in tests/test_examples.py); any other line fails the test.
- ```text blocks are synopses and sample output, and are not run; ```yaml blocks are
  loaded (a scenario) or compared with the shipped file they quote (a sweep).
- Prose may name a command (`drake-aerial plan`) but not spell out a command line with
  flags: that belongs in an sh block, where it is run.
"""

import re
import shlex
from pathlib import Path

import numpy as np
import pytest

from drake_aerial.cli import main
from drake_aerial.scenario import load_scenario, resolve
from drake_aerial.simulation.outputs import metrics, time_series
from drake_aerial.simulation.run import collect_result, simulate

ROOT = Path(__file__).resolve().parent.parent
PAGES = [ROOT / "README.md"] + sorted((ROOT / "docs").glob("*.md"))
SWEEPS_FILE = ROOT / "drake_aerial" / "scenarios" / "sweeps.yaml"
TIMING = ("wall_time_s", "realtime_factor")
SHORT_DURATION = 0.1  # s
MAX_SAMPLES = 1
SHORTENED_COMMANDS = {"simulate", "compare", "sweep"}
FENCE = re.compile(r"^```(\w*)\n(.*?)^```", flags=re.S | re.M)


def blocks_of_text(text: str, language: str) -> list[str]:
    return [body for lang, body in FENCE.findall(text) if lang == language]


def blocks(page: Path, language: str) -> list[str]:
    return blocks_of_text(page.read_text(), language)


def _page_id(page: Path) -> str:
    return str(page.relative_to(ROOT))


def sh_lines(page: Path) -> list[str]:
    """The lines of the page's sh blocks, continuation lines joined, blank lines and
    whole-line comments left out."""
    lines = []
    for block in blocks(page, "sh"):
        for line in block.replace("\\\n", " ").splitlines():
            if line.strip() and not line.lstrip().startswith("#"):
                lines.append(line.strip())
    return lines


def split_comment(line: str) -> tuple[list[str], int]:
    """The line's words without its trailing comment, and the exit code the comment
    names (`# exit N`; 0 without one)."""
    quote, start = None, len(line)
    for i, char in enumerate(line):  # the first # outside quotes starts the comment
        if quote:
            quote = None if char == quote else quote
        elif char in "'\"":
            quote = char
        elif char == "#" and (i == 0 or line[i - 1].isspace()):
            start = i
            break
    match = re.search(r"\bexit (\d+)", line[start:])
    return shlex.split(line[:start]), int(match.group(1)) if match else 0


def _with_short_duration(text: str | None) -> str:
    fields = {"duration": SHORT_DURATION, "metrics_window_start": 0.0}
    if text is None:
        text = "{}"
    text = text.strip()
    assert text.startswith("{") and text.endswith("}"), f"not a YAML mapping: {text}"
    for key, value in fields.items():
        if re.search(rf"\b{key}:", text):
            text = re.sub(rf"\b{key}:\s*[^,}}]+", f"{key}: {value}", text)
        else:
            inner = text[1:-1].strip()
            text = "{" + f"{key}: {value}" + (", " + inner if inner else "") + "}"
    return text


def _first_seeds(seeds: str) -> str:
    if ".." in seeds:
        first, last = (int(s) for s in seeds.split(".."))
        return f"{first}..{min(last, first + MAX_SAMPLES - 1)}"
    return ",".join(seeds.split(",")[:MAX_SAMPLES])


def _flag(args: list[str], name: str) -> int | None:
    return args.index(name) if name in args else None


def shortened(args: list[str], expected: int) -> list[str]:
    """The command-line arguments (after `drake-aerial`) as the test runs them."""
    args = list(args)
    command = args[0]
    if command not in SHORTENED_COMMANDS or expected != 0:
        return args
    i = _flag(args, "--scenario_text")
    if i is None:
        args += ["--scenario_text", _with_short_duration(None)]
    else:
        args[i + 1] = _with_short_duration(args[i + 1])
    if command == "sweep":
        if (i := _flag(args, "--samples")) is not None:
            args[i + 1] = str(min(int(args[i + 1]), MAX_SAMPLES))
        if (i := _flag(args, "--seeds")) is not None:
            args[i + 1] = _first_seeds(args[i + 1])
        if (i := _flag(args, "--workers")) is not None:
            args[i + 1] = "1"
        else:
            args += ["--workers", "1"]
    return args


# ----- the rules themselves ---------------------------------------------------------------
def test_shortening_merges_into_the_lines_own_scenario_text():
    assert shortened(["simulate", "--out", "x"], 0) == [
        "simulate", "--out", "x", "--scenario_text",
        f"{{metrics_window_start: 0.0, duration: {SHORT_DURATION}}}"]
    assert shortened(["sweep", "--scenario_text", "{duration: 4.0, seed: 3}", "--seeds",
                      "10..19", "--workers", "2", "--samples", "200"], 0) == [
        "sweep", "--scenario_text",
        f"{{metrics_window_start: 0.0, duration: {SHORT_DURATION}, seed: 3}}",
        "--seeds", f"10..{10 + MAX_SAMPLES - 1}", "--workers", "1", "--samples",
        str(MAX_SAMPLES)]
    assert shortened(["simulate", "--scenario_name", "steep"], 3) == [
        "simulate", "--scenario_name", "steep"]
    assert shortened(["plan", "--out", "p"], 0) == ["plan", "--out", "p"]
    assert split_comment("drake-aerial plan --out p  # exit 2: refused") == (
        ["drake-aerial", "plan", "--out", "p"], 2)
    assert split_comment('drake-aerial x --scenario_text "{a: 1}"') == (
        ["drake-aerial", "x", "--scenario_text", "{a: 1}"], 0)


@pytest.mark.parametrize("page", PAGES, ids=_page_id)
def test_prose_spells_out_no_command_line(page):
    """A `drake-aerial ... --flag` in prose is not run: it must be in an sh block."""
    prose = FENCE.sub("", page.read_text())
    spans = re.findall(r"`(drake-aerial [^`]*)`", prose)
    assert not [s for s in spans if " -" in s], f"{_page_id(page)}: {spans}"


@pytest.mark.parametrize("page", PAGES, ids=_page_id)
def test_every_sh_line_is_a_command_the_suite_knows(page):
    makefile = (ROOT / "Makefile").read_text()
    for line in sh_lines(page):
        words, _ = split_comment(line)
        if words[0] == "drake-aerial":
            continue
        if words[0] == "make":
            assert re.search(rf"^{re.escape(words[1])}:", makefile, flags=re.M), line
        elif words[0] == ".venv/bin/python" and words[1].startswith(("benchmarks/",
                                                                     "examples/")):
            assert (ROOT / words[1]).is_file(), line
        else:
            pytest.fail(f"{_page_id(page)}: an sh line the suite cannot check: {line}")


# ----- the commands -----------------------------------------------------------------------
PAGES_WITH_COMMANDS = [p for p in PAGES
                       if any(line.startswith("drake-aerial ") for line in sh_lines(p))]


@pytest.mark.parametrize("page", PAGES_WITH_COMMANDS, ids=_page_id)
def test_every_command_of_the_page_exits_as_it_says(page, tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    for line in sh_lines(page):
        words, expected = split_comment(line)
        if words[0] != "drake-aerial":
            continue
        args = shortened(words[1:], expected)
        code = main(args)
        output = capsys.readouterr()
        assert code == expected, (f"{_page_id(page)}: `{line}` (run as {args}) exited "
                                  f"{code}, not {expected}:\n{output.err[-2000:]}")


# ----- the Python blocks ------------------------------------------------------------------
def check_front_door(namespace, output):
    """The README example: the hand-stepped Simulator of make_simulator gives simulate's
    log and metrics, and the plan samples the whole scenario."""
    assert "EE position error RMS" in output and "diverged: False" in output
    result, closed_loop = namespace["result"], namespace["closed_loop"]
    np.testing.assert_array_equal(namespace["log"].data().T, result.logs["plant_state"][1])
    stepped = collect_result(closed_loop, namespace["simulator"])
    example, reference = metrics(stepped, time_series(stepped)), dict(namespace["values"])
    for key in TIMING:
        example.pop(key), reference.pop(key)
    assert example == reference
    scenario = namespace["scenario"]
    plan = namespace["plan"]
    assert plan.column("t")[-1] == pytest.approx(scenario.duration)
    assert len(plan.column("t")) == round(scenario.duration / scenario.plan_time_step) + 1


def check_piecewise_pose(namespace, output):
    """The PiecewisePose example converges, as the same knots given as a
    !PoseKnots (Drake's cubic spline at rest at the ends and its slerp) do."""
    assert "EE error at 6 s" in output
    example = dict(namespace["values"])
    assert example["ee_position_error_final_m"] < 1e-4
    assert example["ee_attitude_error_final_rad"] < 1e-4
    poses = namespace["poses"]
    knots = ("{duration: 6.0, metrics_window_start: 4.0, trajectory: !PoseKnots {"
             f"times: {namespace['times']}, positions: "
             f"{[pose.translation().tolist() for pose in poses]}, quaternions: "
             f"{[pose.rotation().ToQuaternion().wxyz().tolist() for pose in poses]}}}}}")
    scenario = load_scenario(scenario_name="paper_nominal", scenario_text=knots)
    result = simulate(scenario)
    reference = metrics(result, time_series(result))
    for key in TIMING:
        example.pop(key), reference.pop(key)
    assert example == reference


def check_meshcat_replay(namespace, output):
    html = Path("replay.html").read_text()
    assert len(html) > 100_000 and "meshcat" in html.lower()


CHECKS = {  # a block's distinctive text -> what it is held to
    "make_simulator(closed_loop)": check_front_door,
    "MakeCubicLinearWithEndLinearVelocity": check_piecewise_pose,
    "write_replay(": check_meshcat_replay,
}
PYTHON_BLOCKS = [(page, i) for page in PAGES for i, _ in enumerate(blocks(page, "python"))]


def test_the_front_door_and_the_trajectory_examples_are_checked():
    texts = [blocks(page, "python")[i] for page, i in PYTHON_BLOCKS]
    for key in CHECKS:
        assert sum(key in text for text in texts) == 1, key


@pytest.mark.parametrize("page, index", PYTHON_BLOCKS,
                         ids=[f"{_page_id(p)}[{i}]" for p, i in PYTHON_BLOCKS])
def test_every_python_block_runs(page, index, tmp_path, monkeypatch, capsys):
    block = blocks(page, "python")[index]
    monkeypatch.chdir(tmp_path)
    namespace = {}
    exec(compile(block, _page_id(page), "exec"), namespace)
    output = capsys.readouterr().out
    for key, check in CHECKS.items():
        if key in block:
            check(namespace, output)


# ----- the YAML blocks --------------------------------------------------------------------
def _yaml_blocks():
    return [(page, block) for page in PAGES for block in blocks(page, "yaml")]


def test_the_knots_scenario_loads(tmp_path):
    (block,) = [b for _, b in _yaml_blocks() if "!PoseKnots" in b]
    path = tmp_path / "scenarios.yaml"
    path.write_text(block)
    scenario = load_scenario(filename=path, scenario_name="my_knots")
    pose, _ = resolve(scenario).flat_output
    assert pose.end_time() == scenario.duration


def test_every_quoted_sweep_is_the_shipped_one_verbatim():
    shipped = SWEEPS_FILE.read_text()
    names = set(re.findall(r"^(\w+):", shipped, flags=re.M))
    quoted = [b for _, b in _yaml_blocks() if re.match(r"(\w+):", b)
              and re.match(r"(\w+):", b).group(1) in names]
    assert {re.match(r"(\w+):", b).group(1) for b in quoted} >= {"perturbed"}
    for block in quoted:
        start = shipped.index(block.splitlines()[0] + "\n")
        assert shipped[start:start + len(block)] == block
        rest = shipped[start + len(block):]
        assert not rest or rest.startswith("\n"), "the quote stops inside the entry"


# ----- the layout -------------------------------------------------------------------------
def test_the_layout_names_every_module():
    """design.md's Layout lists every module of the package (by file name, under its
    folder)."""
    design = (ROOT / "docs" / "design.md").read_text()
    layout = design[re.search(r"^## \d+\. Layout", design, flags=re.M).start():]
    (tree,) = blocks_of_text(layout, "text")[:1]
    listed = set(re.findall(r"\b(\w+\.py)\b", tree))
    modules = {path.name for path in (ROOT / "drake_aerial").rglob("*.py")
               if "__pycache__" not in path.parts}
    assert modules - listed == set()
    folders = {path.name for path in (ROOT / "drake_aerial").iterdir()
               if path.is_dir() and path.name != "__pycache__"}
    assert {f for f in folders if f"{f}/" not in tree} == set()
