"""Shared helpers of the benchmarks: paths, the Python-system check, statistics, JSON.

The check that a diagram holds no Python system
-----------------------------------------------
:func:`python_systems` walks a Diagram recursively (``Diagram.GetSystems()``)
and reports every system whose class is defined in Python. A class counts as
Python-defined when

- its ``__module__`` starts with ``hybrid_systems`` (all of the project's
  systems), or
- it is not itself a pybind11-bound C++ class: pybind11 puts the marker
  ``_pybind11_conduit_v1_`` into the ``__dict__`` of every class it binds,
  and a Python subclass (``class X(LeafSystem)``) does not get one of its
  own (it only inherits it), or
- the module it comes from is a ``.py`` file rather than a compiled
  extension (catches pydrake's own Python systems such as
  ``pydrake.systems.pyplot_visualizer``).

So ``MultibodyPlant``, ``ConstantVectorSource`` or ``Diagram`` pass, and
``WristForceTorqueSensor`` or any ``LeafSystem`` subclass written in Python
fails.
"""

import importlib.machinery
import json
import math
import platform
import statistics
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

from pydrake.systems.framework import Diagram  # noqa: E402

from hybrid_systems.errors import HybridSystemsError  # noqa: E402

__all__ = [
    "ROOT",
    "RESULTS_DIR",
    "BenchmarkError",
    "walk_systems",
    "is_python_system",
    "python_systems",
    "python_leaf_systems",
    "require_no_python_systems",
    "median",
    "machine_info",
    "write_json",
]

RESULTS_DIR = ROOT / "benchmarks" / "results"

_PYBIND11_MARKER = "_pybind11_conduit_v1_"
_EXTENSION_SUFFIXES = tuple(importlib.machinery.EXTENSION_SUFFIXES)


class BenchmarkError(HybridSystemsError, RuntimeError):
    """A benchmark's set-up does not hold what it must (e.g. a Python system in the floor)."""


def walk_systems(system, prefix=""):
    """(path, system) of ``system`` and, for a Diagram, of every system inside it.

    The path joins the names from the root with ``/``.
    """
    path = f"{prefix}/{system.get_name()}" if prefix else system.get_name()
    found = [(path, system)]
    if isinstance(system, Diagram):
        for child in system.GetSystems():
            found.extend(walk_systems(child, path))
    return found


def is_python_system(system):
    """True when the system's class is defined in Python (module docstring)."""
    cls = type(system)
    if cls.__module__.startswith("hybrid_systems"):
        return True
    if _PYBIND11_MARKER not in vars(cls):
        return True
    module = sys.modules.get(cls.__module__)
    file_name = getattr(module, "__file__", None) or ""
    return not file_name.endswith(_EXTENSION_SUFFIXES)


def python_systems(diagram):
    """Paths and class names of the Python-defined systems in ``diagram``."""
    return [f"{path} ({type(system).__module__}.{type(system).__qualname__})"
            for path, system in walk_systems(diagram) if is_python_system(system)]


def python_leaf_systems(diagram):
    """The Python-defined LeafSystems among :func:`python_systems` (a Python Diagram
    subclass of C++ parts, such as the reference, is no call into Python itself; a
    Python leaf is, at every plant step: docs/benchmarks.md)."""
    return [f"{path} ({type(system).__module__}.{type(system).__qualname__})"
            for path, system in walk_systems(diagram)
            if is_python_system(system) and not isinstance(system, Diagram)]


def require_no_python_systems(diagram, what):
    """Raises BenchmarkError listing them when ``diagram`` holds a Python system."""
    found = python_systems(diagram)
    if found:
        raise BenchmarkError(f"{what} must be built from C++ Drake systems only; "
                             f"Python systems found: {found}")
    return [path for path, _ in walk_systems(diagram)]


def median(values):
    """Median of a non-empty sequence (float)."""
    values = list(values)
    if not values:
        raise BenchmarkError("median of no samples")
    return float(statistics.median(values))


def machine_info():
    """Python, Drake, NumPy versions and the processor, for the record."""
    import importlib.metadata

    import numpy
    try:
        drake_version = importlib.metadata.version("drake")
    except importlib.metadata.PackageNotFoundError:  # a source build of pydrake
        import pydrake
        drake_version = getattr(pydrake, "__version__", "unknown")
    try:
        cpus = len(__import__("os").sched_getaffinity(0))
    except AttributeError:  # not on Linux
        cpus = __import__("os").cpu_count()
    return {"python": platform.python_version(), "drake": drake_version,
            "numpy": numpy.__version__, "machine": platform.machine(),
            "processor": platform.processor() or platform.machine(), "cpus": cpus,
            "platform": platform.platform()}


def _clean(value):
    if isinstance(value, float) and not math.isfinite(value):
        return None
    if isinstance(value, dict):
        return {str(k): _clean(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_clean(v) for v in value]
    if hasattr(value, "tolist") and not isinstance(value, (str, bytes)):
        return _clean(value.tolist())  # numpy arrays and scalars
    return value


def write_json(path, data):
    """Writes ``data`` as indented JSON (non-finite floats become null); returns the path."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(_clean(data), indent=2) + "\n")
    return path
