"""The house rules that a reader can check: small rooms, no import circles, a map that is true,
and the lint, format and type checks that .ci/run runs (so a full test run catches them too)."""

from __future__ import annotations

import ast
import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGE = ROOT / "colearn_cli"
MAX_CLASS_LINES = 250
MAX_MODULE_LINES = 500

#: Still being split (issue 15). Each entry goes when its split lands; nothing is ever added.
OVER_LONG_MODULES: set[str] = set()
OVER_LONG_CLASSES: set[str] = set()


def modules() -> dict[str, Path]:
    """Dotted name -> file, for every module of the package."""
    out = {}
    for path in sorted(PACKAGE.rglob("*.py")):
        parts = list(path.relative_to(ROOT).with_suffix("").parts)
        if parts[-1] == "__init__":
            parts.pop()
        out[".".join(parts)] = path
    return out


def sizes() -> tuple[dict[str, int], dict[str, int]]:
    module_lines, class_lines = {}, {}
    for path in modules().values():
        rel = path.relative_to(ROOT).as_posix()
        text = path.read_text(encoding="utf-8")
        module_lines[rel] = len(text.splitlines())
        for node in ast.walk(ast.parse(text)):
            if isinstance(node, ast.ClassDef):
                class_lines[f"{rel}::{node.name}"] = node.end_lineno - node.lineno + 1
    return module_lines, class_lines


def test_no_module_over_500_lines_and_no_class_over_250_but_those_being_split():
    module_lines, class_lines = sizes()
    long_modules = {m for m, n in module_lines.items() if n > MAX_MODULE_LINES}
    long_classes = {c for c, n in class_lines.items() if n > MAX_CLASS_LINES}
    new = sorted(long_modules - OVER_LONG_MODULES) + sorted(long_classes - OVER_LONG_CLASSES)
    assert not new, "over the size limits (split them; the allow-list only shrinks): " + ", ".join(
        f"{k} ({module_lines.get(k) or class_lines.get(k)} lines)" for k in new
    )
    done = sorted((OVER_LONG_MODULES - long_modules) | (OVER_LONG_CLASSES - long_classes))
    assert not done, f"split already, take them off the allow-list: {done}"


def test_the_size_walk_counts_lines_as_a_reader_does(tmp_path: Path):
    source = "class A:\n" + "    x = 1\n" * 300 + "\n\nclass B:\n    pass\n"
    tree = ast.parse(source)
    lengths = {
        n.name: n.end_lineno - n.lineno + 1 for n in ast.walk(tree) if isinstance(n, ast.ClassDef)
    }
    assert lengths == {"A": 301, "B": 2}


def _type_checking_only(tree: ast.Module) -> set[int]:
    """ids of the nodes under `if TYPE_CHECKING:`: imports for annotations, never run."""
    skip: set[int] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.If):
            test = node.test
            name = test.id if isinstance(test, ast.Name) else getattr(test, "attr", None)
            if name == "TYPE_CHECKING":
                skip.update(id(n) for stmt in node.body for n in ast.walk(stmt))
    return skip


def import_graph() -> dict[str, set[str]]:
    """Module -> the package's modules it imports, at any depth (lazy imports in functions too)."""
    mods = modules()
    graph: dict[str, set[str]] = {}
    for name, path in mods.items():
        tree = ast.parse(path.read_text(encoding="utf-8"))
        skip = _type_checking_only(tree)
        package = name if path.name == "__init__.py" else name.rpartition(".")[0]
        deps: set[str] = set()
        for node in ast.walk(tree):
            if id(node) in skip:
                continue
            if isinstance(node, ast.Import):
                deps.update(a.name for a in node.names if a.name in mods)
            elif isinstance(node, ast.ImportFrom):
                base = node.module or ""
                if node.level:
                    up = package.split(".")[: len(package.split(".")) - node.level + 1]
                    base = ".".join(up + ([node.module] if node.module else []))
                for alias in node.names:
                    if f"{base}.{alias.name}" in mods:
                        deps.add(f"{base}.{alias.name}")
                    elif base in mods:
                        deps.add(base)
        deps.discard(name)
        graph[name] = deps
    return graph


def circles(graph: dict[str, set[str]]) -> list[list[str]]:
    """The strongly connected components of more than one module (Tarjan, iteratively)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    found: list[list[str]] = []
    counter = 0
    for root in graph:
        if root in index:
            continue
        work = [(root, iter(sorted(graph[root])))]
        index[root] = low[root] = counter
        counter += 1
        stack.append(root)
        on_stack.add(root)
        while work:
            v, children = work[-1]
            for w in children:
                if w not in index:
                    index[w] = low[w] = counter
                    counter += 1
                    stack.append(w)
                    on_stack.add(w)
                    work.append((w, iter(sorted(graph.get(w, ())))))
                    break
                if w in on_stack:
                    low[v] = min(low[v], index[w])
            else:
                work.pop()
                if work:
                    low[work[-1][0]] = min(low[work[-1][0]], low[v])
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
    return found


def test_no_module_imports_itself_round_a_circle():
    graph = import_graph()
    assert "colearn_cli.core.episode" in graph["colearn_cli.study"]
    assert circles(graph) == []


def test_the_circle_finder_finds_a_circle():
    graph = {"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}, "e": set()}
    assert circles(graph) == [["a", "b", "c"]]
    assert circles({"a": {"b"}, "b": set()}) == []


def _tool(name: str) -> str:
    return shutil.which(name) or str(Path(sys.executable).with_name(name))


@pytest.mark.parametrize(
    "command",
    [
        ["ruff", "check", "colearn_cli", "tests", "bench"],
        ["ruff", "format", "--check", "colearn_cli", "tests", "bench"],
        ["mypy"],
    ],
    ids=["ruff-check", "ruff-format", "mypy"],
)
def test_lint_format_and_type_checks_are_clean(command: list[str]):
    """The same commands as .ci/run (mypy reads pyproject's [tool.mypy]: strict for core/, store/)."""
    ci = (ROOT / ".ci" / "run").read_text()
    assert " ".join(command) in ci.splitlines()
    out = subprocess.run(
        [_tool(command[0]), *command[1:]], capture_output=True, text=True, cwd=ROOT
    )
    assert out.returncode == 0, out.stdout[-4000:] + out.stderr[-2000:]


def _named_paths(doc: str) -> set[str]:
    text = (ROOT / doc).read_text(encoding="utf-8")
    return set(re.findall(r"`((?:colearn_cli|tests|bench|db|protocols|studies)/[\w./-]*)`", text))


@pytest.mark.parametrize("doc", ["ARCHITECTURE.md", "CONTRIBUTING.md"])
def test_every_path_the_map_names_exists(doc: str):
    named = _named_paths(doc)
    assert len(named) >= (20 if doc == "ARCHITECTURE.md" else 3), named
    missing = sorted(p for p in named if not (ROOT / p.rstrip("/")).exists())
    assert not missing, f"{doc} names paths that do not exist: {missing}"


#: test folders that follow a whole command or a property across the package, not one room
CROSS_CUTTING = {"e2e", "reliability"}


def test_the_test_tree_mirrors_the_package():
    rooms = {p.name for p in PACKAGE.iterdir() if (p / "__init__.py").exists()}
    folders = {
        p.name for p in (ROOT / "tests").iterdir() if p.is_dir() and not p.name.startswith("__")
    }
    assert {"core", "store", "worlds", "tui", "cli"} <= folders
    strays = sorted(folders - rooms - CROSS_CUTTING)
    assert not strays, f"tests/ folders that match no colearn_cli/ subpackage: {strays}"
