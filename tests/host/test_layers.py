"""The layers of workflows/ and the borders between the three wings, read from the source (ast).

Each folder of ``workflows/`` is a layer and imports only its own layer and the ones below
(:data:`LAYERS`, lowest first); no two modules import each other, directly or round a
circle, counting imports inside functions and ``importlib.import_module("...")`` calls.
The checker is shown to fail on a planted tree (:func:`test_checker_reports_a_planted_violation`).
docs/architecture.md describes the layers.
"""
from __future__ import annotations

import ast
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]
LAYERS = ("core", "scene", "run", "sweep", "analysis", "present", "studies", "cli")


# --------------------------------------------------------------------------- the checker
def _module_name(root: Path, path: Path) -> str:
    parts = list(path.relative_to(root).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


def _imported(tree: ast.AST, module: str, is_package: bool, known: set) -> set:
    """Modules (dotted names) imported anywhere in ``tree``, relative imports resolved."""
    here = module.split(".") if is_package else module.split(".")[:-1]
    out = set()
    for n in ast.walk(tree):
        if isinstance(n, ast.Import):
            out.update(a.name for a in n.names)
        elif isinstance(n, ast.ImportFrom):
            base = here[:len(here) - (n.level - 1)] if n.level else []
            target = ".".join(base + (n.module.split(".") if n.module else []))
            for a in n.names:
                sub = f"{target}.{a.name}" if target else a.name
                out.add(sub if sub in known else target)
        elif (isinstance(n, ast.Call) and isinstance(n.func, (ast.Attribute, ast.Name))
              and (n.func.attr if isinstance(n.func, ast.Attribute) else n.func.id) == "import_module"
              and n.args and isinstance(n.args[0], ast.Constant) and isinstance(n.args[0].value, str)):
            out.add(n.args[0].value)
    return out


def import_graph(root: Path, package: str) -> dict:
    """{module of ``package``: set of modules of ``package`` it imports} for every .py below root/package."""
    files = {(_module_name(root, p), p) for p in (root / package).rglob("*.py")}
    known = {m for m, _ in files}
    graph = {}
    for mod, path in sorted(files):
        deps = _imported(ast.parse(path.read_text(), str(path)), mod, path.name == "__init__.py", known)
        graph[mod] = {d for d in deps if d == package or d.startswith(package + ".")} - {mod}
    return graph


def _layer(mod: str, package: str, layers) -> int | None:
    """Index of the module's layer; -1 for the package root (below every layer); None outside a layer."""
    parts = mod.split(".")
    if parts == [package]:
        return -1
    if len(parts) >= 2 and parts[1] in layers:
        return layers.index(parts[1])
    return None


def _cycles(graph: dict) -> list:
    """Strongly connected components with more than one module (Tarjan), each sorted."""
    index, low, stack, on, out = {}, {}, [], set(), []

    def visit(v):
        index[v] = low[v] = len(index)
        stack.append(v)
        on.add(v)
        for w in graph.get(v, ()):
            if w not in graph:
                continue
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                out.append(sorted(comp))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return out


def check_layers(root: Path, package: str, layers=LAYERS) -> list[str]:
    """Every breach of the layering of ``root/package``: a module outside a layer, an import of a
    higher layer, an import circle. Empty when the tree is clean."""
    graph = import_graph(root, package)
    problems = []
    for mod, deps in sorted(graph.items()):
        lm = _layer(mod, package, layers)
        if lm is None:
            problems.append(f"{mod}: not in a layer folder ({', '.join(layers)})")
            continue
        for d in sorted(deps):
            ld = _layer(d, package, layers)
            if ld is not None and ld > lm:
                problems.append(f"{mod} imports {d}: a higher layer ({layers[ld]} above {layers[lm]})")
    problems += [f"import circle: {' <-> '.join(c)}" for c in _cycles(graph)]
    return problems


# --------------------------------------------------------------------------- the real tree
def test_workflows_layers_and_no_circles():
    assert check_layers(REPO, "workflows") == []


def test_every_folder_of_workflows_is_a_layer():
    folders = {p.name for p in (REPO / "workflows").iterdir() if p.is_dir() and p.name != "__pycache__"}
    assert folders == set(LAYERS)
    loose = [p.name for p in (REPO / "workflows").glob("*.py") if p.name != "__init__.py"]
    assert loose == []


def _all_imports(folder: str) -> dict:
    out = {}
    for p in (REPO / folder).rglob("*.py"):
        out[p] = _imported(ast.parse(p.read_text()), "x", False, set())
    return out


def test_the_wings_do_not_cross():
    """workflows/ never imports yade or yade_scripts; yade_scripts/ never imports workflows;
    breakage_plugin/ imports neither, and yade nowhere at module level."""
    for p, mods in _all_imports("workflows").items():
        bad = {m for m in mods if m.split(".")[0] in ("yade", "yade_scripts")}
        assert not bad, (p, bad)
    for p, mods in _all_imports("yade_scripts").items():
        assert not {m for m in mods if m.split(".")[0] == "workflows"}, p
    for p in (REPO / "breakage_plugin").rglob("*.py"):
        tree = ast.parse(p.read_text())
        mods = _imported(tree, "x", False, set())
        assert not {m for m in mods if m.split(".")[0] in ("workflows", "yade_scripts")}, p
        top = _imported(ast.Module(body=[n for n in tree.body if isinstance(n, (ast.Import, ast.ImportFrom))],
                                   type_ignores=[]), "x", False, set())
        assert not {m for m in top if m.split(".")[0] == "yade"}, p


# --------------------------------------------------------------------------- the checker fails when it should
PLANTED = {
    "__init__.py": "",
    "core/__init__.py": "",
    "core/atoms.py": "def f():\n    from ..present import plots  # upward, inside a function\n    return plots\n",
    "present/__init__.py": "",
    "present/plots.py": "from ..core import atoms\n",
    "scene/__init__.py": "",
    "scene/x.py": "def g():\n    from . import y\n    return y\n",
    "scene/y.py": "from pkg.scene import x\n",
    "run/__init__.py": "",
    "run/r.py": "import importlib\nM = importlib.import_module('pkg.studies.s')\n",
    "studies/__init__.py": "",
    "studies/s.py": "",
    "loose.py": "",
}


def test_checker_reports_a_planted_violation(tmp_path):
    for rel, text in PLANTED.items():
        f = tmp_path / "pkg" / rel
        f.parent.mkdir(parents=True, exist_ok=True)
        f.write_text(text)
    problems = check_layers(tmp_path, "pkg")
    assert "pkg.core.atoms imports pkg.present.plots: a higher layer (present above core)" in problems
    assert "pkg.run.r imports pkg.studies.s: a higher layer (studies above run)" in problems
    # core.atoms <-> present.plots is also a circle (through the function-level import)
    assert "import circle: pkg.core.atoms <-> pkg.present.plots" in problems
    assert "import circle: pkg.scene.x <-> pkg.scene.y" in problems
    assert any(p.startswith("pkg.loose: not in a layer folder") for p in problems)
    assert len(problems) == 5, problems
    # and the same tree without the planted imports is clean
    for rel in ("core/atoms.py", "scene/y.py", "run/r.py"):
        (tmp_path / "pkg" / rel).write_text("")
    (tmp_path / "pkg" / "loose.py").unlink()
    assert check_layers(tmp_path, "pkg") == []
