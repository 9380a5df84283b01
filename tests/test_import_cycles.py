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

``package_inits=True`` adds what the statement graph leaves out: importing ``a.b.c`` runs
the ``__init__`` of ``a`` and ``a.b`` first, so it is also an edge to each of those
packages, except the importing module's own packages (Python starts them before the
module itself, so a package that imports its own submodules closes no circle that way).
The loop issue 18 left open ran there: ``velocity_loop.systems`` looked its kind up in
``parts.registry`` (inside a function), which ran ``parts/__init__``, which imports the
velocity-loop kinds, which import ``velocity_loop``. The last two tests hold that no
circle remains with both, at module level and with the function bodies.
"""

import ast
import os
import subprocess
import sys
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


def _package_inits(importer, target, modules):
    """The packages above ``target`` whose ``__init__`` importing it runs, without the
    importer's own packages (already started) and the importer itself."""
    own = importer.split(".")
    own = {".".join(own[:i]) for i in range(1, len(own) + 1)}
    above = target.split(".")
    return {p for p in (".".join(above[:i]) for i in range(1, len(above)))
            if p in modules and p not in own}


def import_graph(package_dir=PACKAGE_DIR, *, function_level=False, package_inits=False):
    """{module: set of the package's modules it imports} (``package_inits``: with the
    package ``__init__`` files those imports run on the way)."""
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
                    if package_inits:
                        graph[name] |= _package_inits(name, target, modules)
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


def _write(root, files):
    for relative, text in files.items():
        path = root / relative
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(text)


def test_the_graph_sees_a_circle_through_a_package_init_and_a_function(tmp_path):
    """The shape of the loop issue 18 left open, on a package written here: a registry
    table in a package whose ``__init__`` imports the kinds, a kind importing a low
    module at module level, the low module reaching the table inside a function."""
    _write(tmp_path, {
        "pkg/__init__.py": "",
        "pkg/low.py": "def kind_of(x):\n    from pkg.reg.table import TABLE\n"
                      "    return TABLE[type(x)]\n",
        "pkg/reg/__init__.py": "from pkg.reg.table import TABLE\nfrom pkg.reg import kind_a\n",
        "pkg/reg/table.py": "TABLE = {}\n",
        "pkg/reg/kind_a.py": "from pkg.reg.table import TABLE\nfrom pkg import low\n",
    })
    pkg = tmp_path / "pkg"
    # The statement graph sees no circle, with or without the function bodies ...
    assert import_circles(import_graph(pkg)) == []
    assert import_circles(import_graph(pkg, function_level=True)) == []
    assert import_graph(pkg, function_level=True)["pkg.low"] == {"pkg.reg.table"}
    # ... the package inits add low -> pkg.reg (its __init__ runs the kinds) ...
    with_inits = import_graph(pkg, function_level=True, package_inits=True)
    assert with_inits["pkg.low"] == {"pkg.reg.table", "pkg.reg"}
    # ... but not a kind's edge to its own package, nor the top package.
    assert with_inits["pkg.reg.kind_a"] == {"pkg.reg.table", "pkg.low"}
    assert import_circles(with_inits) == [["pkg.low", "pkg.reg", "pkg.reg.kind_a"]]
    # At module level the function's import is not there: no circle.
    assert import_circles(import_graph(pkg, package_inits=True)) == []
    # The fix of this tree: the table outside the kinds' package.
    _write(tmp_path, {"pkg/table.py": "TABLE = {}\n",
                      "pkg/low.py": "def kind_of(x):\n    from pkg.table import TABLE\n"
                                    "    return TABLE[type(x)]\n"})
    assert import_circles(import_graph(pkg, function_level=True, package_inits=True)) == []


def test_an_explicit_import_of_its_own_package_is_an_edge(tmp_path):
    """A kind reading a name from its half-initialised package is a circle; a package
    importing its own submodules, and they their siblings, is none."""
    _write(tmp_path, {
        "pkg/__init__.py": "",
        "pkg/reg/__init__.py": "from pkg.reg import kind_a, kind_b\nX = 1\n",
        "pkg/reg/kind_a.py": "from pkg.reg import kind_b\n",
        "pkg/reg/kind_b.py": "import pkg.reg.kind_c\n",
        "pkg/reg/kind_c.py": "",
    })
    pkg = tmp_path / "pkg"
    assert import_circles(import_graph(pkg, function_level=True, package_inits=True)) == []
    _write(tmp_path, {"pkg/reg/kind_c.py": "from pkg.reg import X\n"})
    assert import_circles(import_graph(pkg, package_inits=True)) == [
        ["pkg.reg", "pkg.reg.kind_a", "pkg.reg.kind_b", "pkg.reg.kind_c"]]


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


def test_the_graph_with_package_inits_reads_the_registry_edges():
    """The registry's table is no submodule of the kinds' package: the modules the kinds
    build from reach it without running ``parts/__init__`` (which imports the kinds)."""
    graph = import_graph(function_level=True, package_inits=True)
    for low in ("hybrid_systems.velocity_loop.systems", "hybrid_systems.control.systems",
                "hybrid_systems.force_rows"):
        assert "hybrid_systems.part_registry" in graph[low]
        assert "hybrid_systems.parts" not in graph[low]
    # A module above the kinds imports the package, and with it every kind.
    assert "hybrid_systems.parts" in graph["hybrid_systems.resolve"]


def test_no_import_circle_through_package_inits_at_module_level():
    assert import_circles(import_graph(package_inits=True)) == []


def test_no_import_circle_at_all():
    """Package ``__init__`` files and function-level imports included."""
    assert import_circles(import_graph(function_level=True, package_inits=True)) == []


def test_the_modules_the_kinds_build_from_load_no_kind():
    """What the graph says, in a fresh process: the velocity-loop builders, the controller
    systems and force_rows import the registry's table and no kind; a builder handed a
    built-in config before anything registered the kinds says what to import; importing
    ``hybrid_systems.parts`` registers them."""
    probe = "\n".join([
        "import sys",
        "import hybrid_systems.velocity_loop, hybrid_systems.control.systems",
        "import hybrid_systems.control.compliance_systems, hybrid_systems.force_rows",
        "from hybrid_systems.config import IdealVelocityLoop",
        "from hybrid_systems.errors import ConfigError",
        "from hybrid_systems.part_registry import kind_of, registered_kinds",
        "assert not [m for m in sys.modules if m.startswith('hybrid_systems.parts')]",
        "assert registered_kinds() == []",
        "try:",
        "    kind_of(IdealVelocityLoop())",
        "except ConfigError as exc:",
        "    assert 'importing hybrid_systems.parts registers the built-in kinds' in str(exc)",
        "else:",
        "    raise AssertionError('found a kind nothing registered')",
        "import hybrid_systems.parts",
        "assert kind_of(IdealVelocityLoop()).name == 'IdealVelocityLoop'",
        "from hybrid_systems.part_registry import SLOTS",
        "assert {k.slot for k in registered_kinds()} == set(SLOTS)",
        "print('ok')",
    ])
    out = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True,
                         timeout=300, cwd=PACKAGE_DIR.parent,
                         env={**os.environ, "PYTHONPATH": str(PACKAGE_DIR.parent)})
    assert out.returncode == 0, out.stderr
    assert out.stdout.split()[-1] == "ok"
