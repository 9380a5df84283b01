"""What pydrake costs per plant step for every Python LeafSystem, and the one-line cure.

The mechanism (Drake 1.51.1 and pybind11 2.13.6, read from their sources;
docs/benchmarks.md "Results of issue 23, part 2"):

1. A discrete MultibodyPlant with sampled output ports (Drake's default)
   takes each step in a periodic *unrestricted* update
   (``MultibodyPlant::CalcStepUnrestricted``).
2. After every unrestricted update the Simulator marks its witness functions
   stale (``Simulator::HandleUnrestrictedUpdate`` sets
   ``redetermine_active_witnesses_``), and before integrating the next step
   it asks the whole Diagram for them again
   (``RedetermineActiveWitnessFunctionsIfNecessary`` ->
   ``Diagram::DoGetWitnessFunctions``, which asks every subsystem).
3. pydrake's trampoline for a Python LeafSystem
   (``PyLeafSystemBase::DoGetWitnessFunctions`` in
   bindings/pydrake/systems/framework_py_systems.cc) takes the GIL and asks
   pybind11 whether Python overrides ``DoGetWitnessFunctions``
   (``get_type_override``).
4. pybind11 caches "not overridden" only when the attribute it finds is a C++
   function. ``LeafSystem`` binds no ``DoGetWitnessFunctions`` in Python, so
   the lookup fails: every call does a full attribute lookup that raises and
   clears an AttributeError, plus a frame check, and caches nothing.

So every Python LeafSystem costs one failed attribute lookup per plant step,
whether it does anything at that step or not (about 3-5 us on this machine:
4 empty Python systems took the floor to 0.84-0.91 of itself).

The cure: give the class a ``DoGetWitnessFunctions`` that IS a C++ function,
the bound ``System.GetWitnessFunctions``. pybind11 then finds a C++ function,
caches (class, name) as not overridden after the first step and answers every
later step from the cache; the trampoline falls back to the C++ default, which
is what it did before (these systems declare no witness functions). Behaviour
is unchanged; only the failed lookups are gone.
"""

from pydrake.systems.framework import LeafSystem, System

__all__ = ["no_python_witness_functions", "has_cached_witness_dispatch"]

#: The bound C++ method (an ``instancemethod`` around a pybind11 function):
#: under the trampoline's name it tells pybind11 "not overridden in Python",
#: and called from Python it returns what DoGetWitnessFunctions would.
_CPP_GET_WITNESS_FUNCTIONS = System.__dict__["GetWitnessFunctions"]
_NAME = "DoGetWitnessFunctions"


def no_python_witness_functions(cls):
    """Class decorator for a Python LeafSystem that declares no witness functions.

    Sets ``cls.DoGetWitnessFunctions`` to the C++ ``System.GetWitnessFunctions``
    so that pydrake's per-step query costs a cache lookup instead of a failed
    Python attribute lookup (module docstring). Subclasses inherit it.

    Raises TypeError if ``cls`` is not a LeafSystem subclass, or if it (or a
    base class) overrides ``DoGetWitnessFunctions`` in Python: such a class
    has witness functions, and this decorator would hide them.
    """
    if not (isinstance(cls, type) and issubclass(cls, LeafSystem)):
        raise TypeError(f"no_python_witness_functions expects a LeafSystem subclass; "
                        f"got {cls!r}")
    for klass in cls.__mro__:
        value = klass.__dict__.get(_NAME)
        if value is not None and value is not _CPP_GET_WITNESS_FUNCTIONS:
            raise TypeError(f"{klass.__qualname__} overrides {_NAME} in Python (it has "
                            f"witness functions); do not decorate {cls.__qualname__}")
    cls.DoGetWitnessFunctions = _CPP_GET_WITNESS_FUNCTIONS
    return cls


def has_cached_witness_dispatch(system) -> bool:
    """True if pydrake's per-step witness query of ``system`` is answered from
    pybind11's cache: a C++ system, or a Python LeafSystem whose
    ``DoGetWitnessFunctions`` is the C++ function (:func:`no_python_witness_functions`).

    False for a Python LeafSystem without it (it pays a failed attribute
    lookup per plant step) and for one that overrides it in Python (it is
    called per step, by design).
    """
    if not isinstance(system, LeafSystem) or type(system).__module__.startswith("pydrake"):
        return True
    return getattr(type(system), _NAME, None) is _CPP_GET_WITNESS_FUNCTIONS
