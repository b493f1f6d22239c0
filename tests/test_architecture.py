"""The package layering, read from the source (every ``import``, top-level or inside functions).

- ``spline_msgs_py`` (the wire, the runtime, the node glue, scenario files) imports no other
  package of the project;
- ``spline_plant`` imports only ``spline_msgs_py``; ``spline_controller`` likewise: neither
  imports the other;
- ``spline_stack`` (composition) may import all three;
- no package has an import cycle among its own modules;
- the numerics import neither matplotlib nor a package above them.
"""
from __future__ import annotations

import ast
import sys
from collections.abc import Iterator
from pathlib import Path

import pytest

SRC = Path(__file__).resolve().parents[1] / "src"

#: package -> the project packages it may import (besides itself).
ALLOWED = {
    "spline_msgs_py": set(),
    "spline_plant": {"spline_msgs_py"},
    "spline_controller": {"spline_msgs_py"},
    "spline_stack": {"spline_msgs_py", "spline_plant", "spline_controller"},
}
#: third-party packages that only the composition layer (plots, reports) may import.
PLOTTING = {"matplotlib"}


def _module_name(pkg_root: Path, path: Path) -> str:
    parts = list(path.relative_to(pkg_root.parent).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


def iter_imports(src: Path) -> Iterator[tuple[str, str, int]]:
    """``(module, imported module, line)`` for every import in the project packages under ``src``
    (relative imports resolved)."""
    for pkg in sorted(ALLOWED):
        root = src / pkg / pkg
        for path in sorted(root.rglob("*.py")):
            mod = _module_name(root, path)
            base = mod.split(".") if path.name == "__init__.py" else mod.split(".")[:-1]
            for node in ast.walk(ast.parse(path.read_text(), str(path))):
                if isinstance(node, ast.Import):
                    for alias in node.names:
                        yield mod, alias.name, node.lineno
                elif isinstance(node, ast.ImportFrom):
                    if node.level:
                        target = ".".join(base[: len(base) - node.level + 1] + ([node.module] if node.module else []))
                        names = [f"{target}.{a.name}" for a in node.names] if not node.module else [target]
                        for t in names:
                            yield mod, t, node.lineno
                    else:
                        yield mod, node.module or "", node.lineno


def violations(src: Path) -> list[str]:
    out = []
    for mod, target, line in iter_imports(src):
        pkg, top = mod.split(".")[0], target.split(".")[0]
        if top in ALLOWED and top != pkg and top not in ALLOWED[pkg]:
            out.append(f"{mod}:{line} imports {target} ({pkg} may import only {sorted(ALLOWED[pkg]) or 'none'})")
        if top in PLOTTING and pkg != "spline_stack":
            out.append(f"{mod}:{line} imports {target} (plotting belongs in spline_stack)")
    return out


def cycles(src: Path) -> list[list[str]]:
    """Import cycles among the modules of each package (module-level and function-level)."""
    modules = set()
    for pkg in ALLOWED:
        root = src / pkg / pkg
        modules |= {_module_name(root, p) for p in root.rglob("*.py")}
    graph: dict[str, set[str]] = {m: set() for m in modules}
    for mod, target, _ in iter_imports(src):
        while target and target not in modules:  # "pkg.mod.name" -> "pkg.mod"
            target = target.rpartition(".")[0]
        if target and target != mod and target.split(".")[0] == mod.split(".")[0]:
            # importing a package's submodule runs the package's __init__, which is not a cycle
            # unless __init__ itself imports back; both are edges of the graph as written
            if not mod.startswith(target + "."):
                graph[mod].add(target)
    found: list[list[str]] = []
    state: dict[str, int] = {}
    stack: list[str] = []

    def visit(m: str) -> None:
        state[m] = 1
        stack.append(m)
        for t in sorted(graph[m]):
            if state.get(t) == 1:
                found.append(stack[stack.index(t):] + [t])
            elif t not in state:
                visit(t)
        stack.pop()
        state[m] = 2

    sys.setrecursionlimit(max(sys.getrecursionlimit(), 10_000))
    for m in sorted(graph):
        if m not in state:
            visit(m)
    return found


def test_package_layering_holds() -> None:
    assert violations(SRC) == []


def test_no_import_cycles_inside_a_package() -> None:
    assert cycles(SRC) == []


def _tree(tmp_path: Path, files: dict[str, str]) -> Path:
    for pkg in ALLOWED:
        (tmp_path / pkg / pkg).mkdir(parents=True)
        (tmp_path / pkg / pkg / "__init__.py").write_text("")
    for rel, text in files.items():
        (tmp_path / rel).write_text(text)
    return tmp_path


@pytest.mark.parametrize("rel, text", [
    ("spline_controller/spline_controller/bad.py", "from spline_plant.models import make_model\n"),
    ("spline_plant/spline_plant/bad.py", "def f():\n    import spline_controller.builders\n"),
    ("spline_msgs_py/spline_msgs_py/bad.py", "from spline_stack import cli\n"),
    ("spline_plant/spline_plant/bad.py", "import matplotlib.pyplot as plt\n"),
])
def test_a_forbidden_import_is_reported(tmp_path: Path, rel: str, text: str) -> None:
    src = _tree(tmp_path, {rel: text})
    found = violations(src)
    assert len(found) == 1 and found[0].startswith(rel.split("/", 1)[1].replace("/", ".")[:-3])


def test_an_import_cycle_is_reported(tmp_path: Path) -> None:
    src = _tree(tmp_path, {"spline_plant/spline_plant/a.py": "from . import b\n",
                           "spline_plant/spline_plant/b.py": "from .a import x\n"})
    assert cycles(src) == [["spline_plant.a", "spline_plant.b", "spline_plant.a"]]


ROOTS = {
    "spline_msgs_py": "spline_msgs_py.errors:SplineMsgsError",
    "spline_plant": "spline_plant.errors:PlantError",
    "spline_controller": "spline_controller.errors:ControllerError",
    "spline_stack": "spline_stack.errors:StackError",
}


@pytest.mark.parametrize("pkg", sorted(ROOTS))
def test_every_exception_of_a_package_is_under_its_root(pkg: str) -> None:
    import importlib

    mod_name, root_name = ROOTS[pkg].split(":")
    root = getattr(importlib.import_module(mod_name), root_name)
    pkg_root = SRC / pkg / pkg
    defined = []
    for path in sorted(pkg_root.rglob("*.py")):
        name = _module_name(pkg_root, path)
        if name.endswith("__main__"):
            continue
        module = importlib.import_module(name)
        for obj in vars(module).values():
            if isinstance(obj, type) and issubclass(obj, Exception) and obj.__module__ == name:
                defined.append(obj)
    assert defined, pkg
    assert [c.__qualname__ for c in defined if not issubclass(c, root)] == []
