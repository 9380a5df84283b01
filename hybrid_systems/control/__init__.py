"""The hybrid force/motion controller of the paper's Fig. 1.

``laws``: the control laws as pure NumPy functions; ``systems``: the Drake
systems that wrap them and the ``AddHybridController`` entry point.
"""

import importlib

# The names load with hybrid_systems.control.systems when first used (PEP 562):
# importing a light submodule (control.defaults) does not build the controller's
# systems and their imports.
__all__ = [
    "AddHybridController",
    "CartesianApproachReference",
    "ConnectHybridController",
    "ContactSwitch",
    "HybridControllerSystems",
    "HybridForceMotionController",
]


def __getattr__(name):
    if name in __all__:
        value = getattr(importlib.import_module(f"{__name__}.systems"), name)
        globals()[name] = value
        return value
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
