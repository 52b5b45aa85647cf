"""The package's import graph: layers import downward only.

Walks every module's AST (imports at the top and inside functions alike) and fails on an
import of the CLI from the library, a cycle between packages or between modules, a module
over 600 lines, or a private name imported from another module.
"""
from __future__ import annotations

import ast
import functools
import subprocess
import sys
from pathlib import Path


PKG = Path(__file__).resolve().parents[1] / "modten_design"

#: The base modules at the package's top level: everything may use them.
BASE = {"errors", "units", "files", "resources", "tomlfile", "interrupts", "limits", "versions",
        "sysinfo", "__init__"}


def _modules():
    for path in sorted(PKG.rglob("*.py")):
        rel = path.relative_to(PKG).with_suffix("")
        parts = list(rel.parts)
        if parts[-1] == "__init__" and len(parts) > 1:
            parts = parts[:-1]
            is_pkg = True
        else:
            is_pkg = parts == ["__init__"]
        yield path, ".".join(parts), is_pkg


def _imports(path, module, is_pkg):
    """(imported module, [names], line) for every import in ``path``, absolute under the
    package (``errors``, ``statics.solver``, …); imports of other packages are skipped."""
    tree = ast.parse(path.read_text(), filename=str(path))
    here = module.split(".") if module != "__init__" else []
    package = here if is_pkg else here[:-1]
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom):
            if node.level:
                base = package[: len(package) - (node.level - 1)]
                target = base + (node.module.split(".") if node.module else [])
            elif node.module and node.module.split(".")[0] == "modten_design":
                target = node.module.split(".")[1:]
            else:
                continue
            names = [a.name for a in node.names]
            if not target:      # from .. import x: x is a module or a name of __init__
                for n in names:
                    if (PKG / f"{n}.py").is_file() or (PKG / n / "__init__.py").is_file():
                        yield n, [], node.lineno
                    else:
                        yield "__init__", [n], node.lineno
                continue
            yield ".".join(target), names, node.lineno
        elif isinstance(node, ast.Import):
            for a in node.names:
                if a.name.split(".")[0] == "modten_design" and "." in a.name:
                    yield a.name.split(".", 1)[1], [], node.lineno


def _unit(module):
    """The node of the package graph a module belongs to: its sub-package, or itself."""
    return module.split(".")[0]


@functools.lru_cache(maxsize=None)
def graph():
    """(path, module, its imports) of every module of the package, parsed when a test first
    asks (at import it cost every xdist worker's collection 1.7 s, and a collecting
    subprocess as much)."""
    return tuple((path, module, list(_imports(path, module, is_pkg)))
                 for path, module, is_pkg in _modules())


def test_the_library_never_imports_the_cli():
    bad = [f"{path.relative_to(PKG.parent)}:{line} imports {target}"
           for path, module, imports in graph() if _unit(module) != "cli"
           for target, _, line in imports if _unit(target) == "cli"]
    assert not bad, "\n".join(bad)


def test_no_private_names_across_modules():
    bad = []
    for path, module, imports in graph():
        for target, names, line in imports:
            if target == module:
                continue
            for n in names:
                if n.startswith("_") and not n.startswith("__"):
                    bad.append(f"{path.relative_to(PKG.parent)}:{line}: {n} from {target}")
            last = target.split(".")[-1]
            if last.startswith("_") and not last.startswith("__") and \
                    _unit(target) != _unit(module):
                bad.append(f"{path.relative_to(PKG.parent)}:{line}: private module {target}")
    assert not bad, "\n".join(bad)


def _package_edges():
    edges = {}
    for path, module, imports in graph():
        a = _unit(module)
        for target, _, line in imports:
            b = _unit(target)
            if a != b and a not in BASE and b not in BASE:
                edges.setdefault(a, {}).setdefault(b, f"{path.relative_to(PKG.parent)}:{line}")
    return edges


def _find_cycle(edges):
    state, stack = {}, []

    def visit(n):
        state[n] = 1
        stack.append(n)
        for m in edges.get(n, {}):
            if state.get(m) == 1:
                return stack[stack.index(m):] + [m]
            if m not in state:
                cyc = visit(m)
                if cyc:
                    return cyc
        stack.pop()
        state[n] = 2
        return None

    for n in sorted(edges):
        if n not in state:
            cyc = visit(n)
            if cyc:
                return cyc
    return None


def test_no_cycle_between_packages():
    edges = _package_edges()
    cycle = _find_cycle(edges)
    where = [edges[a][b] for a, b in zip(cycle, cycle[1:])] if cycle else []
    assert cycle is None, " -> ".join(cycle) + "\n" + "\n".join(where)


def _layers():
    """{unit: depth} from the drawing in docs/architecture.md, 0 at the top; the base modules
    (the lines naming only base modules) all get the bottom depth."""
    drawing = (PKG.parent / "docs" / "architecture.md").read_text().split("```")[1]
    depth, layers, base = -1, {}, []
    for line in drawing.splitlines():
        if not line or line[0] == " ":
            continue
        names = [w for w in line.split("  ")[0].split() if w.endswith(("/", ".py"))]
        if names and all(n.endswith(".py") and n[:-3] in BASE for n in names):
            base += [n[:-3] for n in names]
        elif names:
            depth += 1
            layers.update({n.rstrip("/").removesuffix(".py"): depth for n in names})
    return {**layers, **{n: depth + 1 for n in base}}


def test_the_drawing_lists_every_package_and_the_base():
    layers = _layers()
    units = {_unit(m) for m in modules()} - {"__init__"}
    assert not units - set(layers), f"add to docs/architecture.md: {sorted(units - set(layers))}"
    assert not set(layers) - units, f"not in the package: {sorted(set(layers) - units)}"
    assert layers["cli"] == 0 and layers["errors"] == max(layers.values())


def test_no_arrow_up_the_drawing():
    """Every import between packages points down docs/architecture.md's drawing."""
    layers = _layers()
    bad = [f"{where}: {a} imports {b}, drawn above it"
           for a, targets in _package_edges().items() for b, where in targets.items()
           if a in layers and b in layers and layers[b] <= layers[a]]
    assert not bad, "\n".join(bad)


def test_the_inverse_core_sits_below_design_and_calibration():
    """``inverse/`` (the shared NLP core and tension finding) imports neither of its users;
    design and calibration are siblings above it and import each other not at all."""
    below = {"inverse": {"design", "calibration"}, "design": {"calibration"},
             "calibration": {"design"}}
    bad = [f"{path.relative_to(PKG.parent)}:{line} imports {target}"
           for path, module, imports in graph() if _unit(module) in below
           for target, _, line in imports if _unit(target) in below[_unit(module)]]
    assert not bad, "\n".join(bad)
    assert {"design", "calibration"} <= set(_package_edges()["cli"])


def test_no_module_of_a_package_is_named_by_a_prefix():
    """Files named by a common prefix (``inverse/calibration_*.py`` were six) are a package
    asking to exist: within a package, no three modules share a ``word_`` prefix."""
    bad = []
    for pkg in sorted(p for p in PKG.iterdir() if (p / "__init__.py").is_file()):
        stems = [f.stem for f in pkg.glob("*.py") if f.stem != "__init__"]
        prefixes = {}
        for stem in stems:
            if "_" in stem.strip("_"):
                prefixes.setdefault(stem.strip("_").split("_")[0], []).append(stem)
        bad += [f"{pkg.name}/: {', '.join(sorted(v))}" for k, v in prefixes.items()
                if len(v) >= 3]
    assert not bad, "\n".join(bad)


@functools.lru_cache(maxsize=None)
def modules():
    """The dotted names of every module of the package."""
    return frozenset(module for _, module, _ in graph())


def _module_edges():
    """module -> {imported module: where}; ``from pkg import name`` is an arrow to the
    submodule ``pkg.name`` if there is one, else to ``pkg`` (its ``__init__``)."""
    edges = {}
    for path, module, imports in graph():
        for target, names, line in imports:
            nodes = {f"{target}.{n}" if f"{target}.{n}" in modules() else target
                     for n in names} or {target}
            for node in nodes - {module}:
                if node in modules():
                    edges.setdefault(module, {}).setdefault(
                        node, f"{path.relative_to(PKG.parent)}:{line}")
    return edges


def test_every_import_resolves_to_a_module_of_the_package():
    """The graph the cycle tests walk is complete: every import names a module."""
    bad = [f"{path.relative_to(PKG.parent)}:{line} imports {target}"
           for path, module, imports in graph() for target, _, line in imports
           if target not in modules()]
    assert not bad, "\n".join(bad)


def test_no_cycle_between_modules():
    """No two modules import each other, directly or around a longer loop (an import inside
    a function counts: it hides a circle from Python, not from a reader)."""
    edges = _module_edges()
    cycle = _find_cycle(edges)
    where = [edges[a][b] for a, b in zip(cycle, cycle[1:])] if cycle else []
    assert cycle is None, " -> ".join(cycle) + "\n" + "\n".join(where)


def test_no_module_over_600_lines():
    """One concept per module: none is longer than 600 lines."""
    long = {str(path.relative_to(PKG.parent)): n for path, _, _ in graph()
            if (n := len(path.read_text().splitlines())) > 600}
    assert not long, long


def test_the_cycle_finder_finds_a_cycle():
    assert _find_cycle({"a": {"b": ""}, "b": {"c": ""}, "c": {"a": ""}}) == ["a", "b", "c", "a"]
    assert _find_cycle({"a": {"b": ""}, "b": {"c": ""}}) is None
    # the module graph holds arrows of imports inside functions and of `from . import x`
    edges = _module_edges()
    assert "stiffness.paper" in edges["stiffness.default"]           # inside a function
    assert "cad.kernel" in edges["cad.mesh"] and "cad" not in edges["cad.mesh"]


def test_base_modules_import_only_base_modules():
    bad = [f"{path.relative_to(PKG.parent)}:{line} imports {target}"
           for path, module, imports in graph() if module in BASE - {"__init__"}
           for target, _, line in imports if _unit(target) not in BASE]
    assert not bad, "\n".join(bad)


def test_import_is_quick_and_loads_no_heavy_dependency():
    code = ("import sys, time; t = time.perf_counter(); import modten_design; "
            "dt = time.perf_counter() - t; "
            "heavy = [m for m in ('casadi', 'skfem', 'trimesh', 'manifold3d', 'matplotlib', "
            "'scipy', 'numpy') if m in sys.modules]; print(dt, ','.join(heavy))")
    # the best of three runs: a busy machine may slow one
    runs = [subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                           check=True, cwd=PKG.parent).stdout.split() for _ in range(3)]
    assert min(float(r[0]) for r in runs) < 0.3
    assert all(len(r) == 1 for r in runs), f"heavy modules imported: {runs[0][1:]}"
