"""No import circle among the modules of hybrid_systems/ (issue 18, item 4).

The graph: one node per module of the package (a package is its ``__init__``), an edge
A -> B for every import statement that runs when A is imported (the module body,
including class bodies and module-level ``if``/``try`` blocks; not inside functions,
and not under ``if TYPE_CHECKING:``). ``from P import name`` is an edge to the
submodule P.name when that is a module, else to P. The parent packages Python imports
implicitly on the way are no edges (every submodule would close a circle with a package
``__init__`` that imports it). A circle is a strongly connected component of two or more
modules, or a module that imports itself.

``function_level=True`` adds the imports inside functions: those run only when called,
after every module involved is fully imported, so they cannot fail on a half-initialised
module, but they still tie the modules into one; the issue asks for none at either
level, and the last test holds that.
"""

import ast
from pathlib import Path

PACKAGE_DIR = Path(__file__).resolve().parents[1] / "hybrid_systems"


def _module_names(package_dir):
    names = {}
    for path in sorted(package_dir.rglob("*.py")):
        parts = list(path.relative_to(package_dir.parent).with_suffix("").parts)
        if parts[-1] == "__init__":
            parts = parts[:-1]
        names[".".join(parts)] = path
    return names


def _is_type_checking(test):
    return (isinstance(test, ast.Name) and test.id == "TYPE_CHECKING") or (
        isinstance(test, ast.Attribute) and test.attr == "TYPE_CHECKING")


def _import_nodes(tree, function_level):
    """The import statements that run at import of the module (and, with
    ``function_level``, those inside functions)."""
    found = []

    def visit(node):
        for child in ast.iter_child_nodes(node):
            if isinstance(child, (ast.Import, ast.ImportFrom)):
                found.append(child)
            elif isinstance(child, (ast.FunctionDef, ast.AsyncFunctionDef, ast.Lambda)):
                if function_level:
                    visit(child)
            elif isinstance(child, ast.If) and _is_type_checking(child.test):
                for orelse in child.orelse:
                    visit_one(orelse)
            else:
                visit(child)

    def visit_one(node):
        if isinstance(node, (ast.Import, ast.ImportFrom)):
            found.append(node)
        else:
            visit(node)

    visit(tree)
    return found


def import_graph(package_dir=PACKAGE_DIR, *, function_level=False):
    """{module: set of the package's modules it imports}."""
    package = package_dir.name
    modules = _module_names(package_dir)
    graph = {name: set() for name in modules}
    for name, path in modules.items():
        is_package = path.name == "__init__.py"
        for node in _import_nodes(ast.parse(path.read_text(), str(path)), function_level):
            if isinstance(node, ast.Import):
                targets = [alias.name for alias in node.names]
            else:
                if node.level:
                    base = name.split(".") if is_package else name.split(".")[:-1]
                    base = base[:len(base) - (node.level - 1)]
                    source = ".".join(base + ([node.module] if node.module else []))
                else:
                    source = node.module
                targets = []
                for alias in node.names:
                    sub = f"{source}.{alias.name}"
                    targets.append(sub if sub in modules else source)
            for target in targets:
                # ``import a.b.c`` imports a.b.c (its parents implicitly).
                while target and target not in modules and "." in target:
                    target = target.rsplit(".", 1)[0]
                if target in modules and target.split(".")[0] == package:
                    graph[name].add(target)
    return graph


def import_circles(graph):
    """The strongly connected components of two or more modules (and self-imports),
    each sorted, by Tarjan's algorithm."""
    index, low, on_stack, stack, circles = {}, {}, set(), [], []
    counter = [0]

    def connect(v):
        index[v] = low[v] = counter[0]
        counter[0] += 1
        stack.append(v)
        on_stack.add(v)
        for w in sorted(graph[v]):
            if w not in index:
                connect(w)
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
            if len(component) > 1 or v in graph[v]:
                circles.append(sorted(component))

    for v in sorted(graph):
        if v not in index:
            connect(v)
    return sorted(circles)


def test_the_circle_finder_finds_a_circle_and_only_circles():
    graph = {"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}, "e": {"e"}, "f": set()}
    assert import_circles(graph) == [["a", "b", "c"], ["e"]]
    assert import_circles({"a": {"b"}, "b": set()}) == []


def test_the_graph_of_a_package_with_a_circle(tmp_path):
    """Every spelling of an import on a package written here: absolute, relative,
    ``from P import submodule``, ``import a.b``; TYPE_CHECKING and function bodies."""
    pkg = tmp_path / "pkg"
    (pkg / "sub").mkdir(parents=True)
    (pkg / "__init__.py").write_text("")
    (pkg / "sub" / "__init__.py").write_text("from .c import VALUE\n")
    (pkg / "a.py").write_text("import os\nfrom pkg import b\n")
    (pkg / "b.py").write_text("from .sub import c\n")
    (pkg / "sub" / "c.py").write_text(
        "from typing import TYPE_CHECKING\n"
        "if TYPE_CHECKING:\n    from pkg import d\n"
        "try:\n    import pkg.a as a\nexcept ImportError:\n    pass\n"
        "VALUE = 1\n")
    (pkg / "d.py").write_text("def f():\n    from pkg.sub import VALUE\n    return VALUE\n"
                              "class K:\n    from pkg import e\n")
    (pkg / "e.py").write_text("from . import d\n")
    graph = import_graph(pkg)
    assert graph["pkg.a"] == {"pkg.b"}
    assert graph["pkg.b"] == {"pkg.sub.c"}
    assert graph["pkg.sub"] == {"pkg.sub.c"}
    assert graph["pkg.sub.c"] == {"pkg.a"}
    assert graph["pkg.d"] == {"pkg.e"}
    assert import_circles(graph) == [["pkg.a", "pkg.b", "pkg.sub.c"], ["pkg.d", "pkg.e"]]
    with_functions = import_graph(pkg, function_level=True)
    assert with_functions["pkg.d"] == {"pkg.e", "pkg.sub"}


def test_the_graph_reads_the_imports_that_run_at_import():
    graph = import_graph()
    # Module-level imports of known modules (cli.py, commands/run.py at the time of writing).
    assert "hybrid_systems.errors" in graph["hybrid_systems.cli"]
    assert "hybrid_systems.commands.common" in graph["hybrid_systems.cli"]
    assert "hybrid_systems.runner" in graph["hybrid_systems.commands.run"]
    # The runner imports the plotting module inside a function only.
    assert "hybrid_systems.plotting" not in graph["hybrid_systems.runner"]
    assert "hybrid_systems.plotting" in import_graph(function_level=True)["hybrid_systems.runner"]


def test_no_import_circle_at_module_level():
    assert import_circles(import_graph()) == []


def test_no_import_circle_through_function_level_imports():
    assert import_circles(import_graph(function_level=True)) == []
