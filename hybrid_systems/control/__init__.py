"""The hybrid force/motion controller of the paper's Fig. 1.

``laws``: the control laws as pure NumPy functions; ``systems``: the Drake
systems that wrap them and the ``AddHybridController`` entry point.
"""

from hybrid_systems.control.systems import (
    AddHybridController,
    CartesianApproachReference,
    ConnectHybridController,
    ContactSwitch,
    HybridControllerSystems,
    HybridForceMotionController,
)

__all__ = [
    "AddHybridController",
    "CartesianApproachReference",
    "ConnectHybridController",
    "ContactSwitch",
    "HybridControllerSystems",
    "HybridForceMotionController",
]
