"""The package is layered: with each subpackage and each top-level module a node, and an
edge where a module of one imports the other (at any place in the module, lazily or not),
no layer imports a higher one, and the graph has no cycle."""

import ast
import pathlib

import drake_aerial

PACKAGE = pathlib.Path(drake_aerial.__file__).resolve().parent

#: Bottom to top: a node imports only nodes of its own layer or below. "drake_aerial" is
#: the package's own __init__ (its public face).
LAYERS = (
    # leaves: the size bounds, the input checks, strict YAML (and the two-pass loading of
    # named entries), the atomic file writes
    ("bounds", "validation", "yaml_input", "atomic", "kernel_cache", "scenario_files"),
    ("math",),                 # SO(3) and jets, pure math
    ("model",),                # the parameters, the SDFormat model and its plant
    ("dynamics",),             # the dynamics in the paper's coordinates
    ("planning",),             # flat outputs, the flatness inverse, feed-forward, plans
    ("control",),              # the control laws, pure math
    ("sensing",),              # the sensors' models and the state estimator, pure math
    ("systems",),              # the paper's blocks as Drake systems
    ("visualization",),        # Meshcat
    ("loop",),                 # the closed loop's builder: the bus, a module per feature
    ("scenario",),             # the typed Scenario and its YAML loading
    ("simulation",),           # the closed-loop diagram, simulate, outputs, figures
    ("quadrotor",),            # the baseline of compare
    ("experiments",),          # compare, sweeps, the plan and optimize files
    ("warmup",),               # compiling every kernel ahead (drake-aerial compile)
    ("drake_aerial",),         # the package's face
    ("cli",),                  # the commands
)


def _node(root: pathlib.Path, parts: list) -> str:
    """The node of a module given by its dotted parts below the package."""
    if not parts:
        return root.name
    return parts[0]


def import_edges(root: pathlib.Path) -> dict:
    """{(importer, imported): [where, ...]} between the nodes of the package at ``root``
    (absolute imports of it and relative ones); ``where`` is "path:line"."""
    package = root.name
    edges = {}
    for path in sorted(root.rglob("*.py")):
        rel = list(path.relative_to(root).with_suffix("").parts)
        here = root.name if rel == ["__init__"] else rel[0]
        module = rel[:-1] if rel[-1] == "__init__" else rel   # its dotted name
        for statement in ast.walk(ast.parse(path.read_text(), filename=str(path))):
            targets = []
            if isinstance(statement, ast.Import):
                targets = [alias.name.split(".")[1:] for alias in statement.names
                           if alias.name.split(".")[0] == package]
            elif isinstance(statement, ast.ImportFrom):
                if statement.level:  # relative to this module's package
                    is_package = rel[-1] == "__init__"
                    base = module[:len(module) - statement.level + (1 if is_package else 0)]
                    stem = base + (statement.module.split(".") if statement.module else [])
                elif statement.module and statement.module.split(".")[0] == package:
                    stem = statement.module.split(".")[1:]
                else:
                    continue
                # `from package import name`: a subpackage or module, or the face's name.
                targets = ([stem] if stem else
                           [[alias.name] if _is_module(root, alias.name) else []
                            for alias in statement.names])
            for target in targets:
                there = _node(root, target)
                if there != here:
                    where = f"{path.relative_to(root.parent)}:{statement.lineno}"
                    edges.setdefault((here, there), []).append(where)
    return edges


def _is_module(root: pathlib.Path, name: str) -> bool:
    return (root / name).is_dir() or (root / f"{name}.py").is_file()


def nodes_of(root: pathlib.Path) -> set:
    names = {path.stem for path in root.glob("*.py") if path.stem != "__init__"}
    names |= {path.name for path in root.iterdir()
              if path.is_dir() and (path / "__init__.py").is_file()}
    return names | {root.name}


def cycles(nodes: set, edges: dict) -> list:
    """The strongly connected components of more than one node (Tarjan)."""
    successors = {v: sorted({b for a, b in edges if a == v}) for v in nodes}
    index, low, stack, on_stack, found = {}, {}, [], set(), []

    def visit(v):
        index[v] = low[v] = len(index)
        stack.append(v)
        on_stack.add(v)
        for w in successors.get(v, ()):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            component = []
            while True:
                w = stack.pop()
                on_stack.discard(w)
                component.append(w)
                if w == v:
                    break
            if len(component) > 1:
                found.append(sorted(component))

    for v in sorted(nodes):
        if v not in index:
            visit(v)
    return found


def back_arrows(edges: dict, layers=LAYERS) -> list:
    """'importer -> imported (where)' for every edge from a layer to a higher one."""
    level = {name: i for i, layer in enumerate(layers) for name in layer}
    return [f"{a} -> {b} ({', '.join(where)})" for (a, b), where in sorted(edges.items())
            if level[a] < level[b]]


def test_every_folder_and_top_level_module_has_a_layer():
    declared = {name for layer in LAYERS for name in layer}
    edges = import_edges(PACKAGE)
    nodes = nodes_of(PACKAGE) | {n for edge in edges for n in edge}
    assert nodes - declared == set(), "declare the layer of each in LAYERS"
    assert declared - nodes == set(), "LAYERS names what is not in the package"


def test_no_layer_imports_a_higher_one():
    assert back_arrows(import_edges(PACKAGE)) == []


def test_the_folder_level_import_graph_is_acyclic():
    edges = import_edges(PACKAGE)
    assert cycles(nodes_of(PACKAGE), edges) == []
    # The graph is the package's (not an empty one): the closed loop wires the systems,
    # the commands run the experiments.
    assert ("simulation", "systems") in edges and ("cli", "experiments") in edges


def _write(root: pathlib.Path, files: dict) -> None:
    for name, text in files.items():
        path = root / name
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(text)


def test_the_checks_find_a_back_arrow_and_a_cycle_in_any_import_form(tmp_path):
    root = tmp_path / "pkg"
    _write(root, {
        "__init__.py": "from pkg.top import run\n",
        "low/__init__.py": "",
        "low/a.py": "def f():\n    from pkg.high import b  # lazy\n",
        "high/__init__.py": "",
        "high/b.py": "from ..low import a\nimport pkg.leaf\n",
        "leaf.py": "",
        "top.py": "from pkg import high\nfrom . import leaf\nimport os\n",
    })
    edges = import_edges(root)
    assert set(edges) == {("low", "high"), ("high", "low"), ("high", "leaf"),
                          ("top", "high"), ("top", "leaf"), ("pkg", "top")}
    assert edges[("low", "high")] == ["pkg/low/a.py:2"]
    assert cycles(nodes_of(root), edges) == [["high", "low"]]
    layers = (("leaf",), ("low",), ("high",), ("top",), ("pkg",))
    assert back_arrows(edges, layers) == ["low -> high (pkg/low/a.py:2)"]
    del edges[("low", "high")]
    assert cycles(nodes_of(root), edges) == [] and back_arrows(edges, layers) == []


#: Inside loop/: the modules every step may import; only the registry imports the steps.
LOOP_SHARED = {"builder", "step"}


def loop_module_edges(root: pathlib.Path = PACKAGE / "loop") -> dict:
    """{(module, module): [line, ...]} of imports between the modules of loop/."""
    edges = {}
    for path in sorted(root.glob("*.py")):
        for statement in ast.walk(ast.parse(path.read_text(), filename=str(path))):
            names = []
            if isinstance(statement, ast.ImportFrom) and statement.module:
                names = [statement.module] + [f"{statement.module}.{alias.name}"
                                              for alias in statement.names]
            elif isinstance(statement, ast.Import):
                names = [alias.name for alias in statement.names]
            targets = {name.split(".")[2] for name in names
                       if name.split(".")[:2] == ["drake_aerial", "loop"]
                       and len(name.split(".")) > 2}
            for target in sorted(targets):
                if (root / f"{target}.py").is_file() and target != path.stem:
                    edges.setdefault((path.stem, target), []).append(statement.lineno)
    return edges


def test_the_loops_feature_modules_import_no_other_step():
    """A feature is one module: it reads the others through the bus, never their code;
    the builder and the step record import no step."""
    edges = loop_module_edges()
    offending = sorted(f"{a} -> {b}" for a, b in edges
                       if a != "registry" and b not in LOOP_SHARED)
    assert offending == []
    assert not any(a in LOOP_SHARED and b not in LOOP_SHARED for a, b in edges)
    assert ("registry", "rotors") in edges and ("rotors", "step") in edges


def test_the_loop_module_check_finds_a_step_importing_another(tmp_path):
    (tmp_path / "step.py").write_text("")
    (tmp_path / "rotors.py").write_text("from drake_aerial.loop.step import Step\n")
    (tmp_path / "contact.py").write_text("import os\n\n"
                                         "def f():\n    from drake_aerial.loop import rotors\n")
    assert loop_module_edges(tmp_path) == {("rotors", "step"): [1], ("contact", "rotors"): [4]}
