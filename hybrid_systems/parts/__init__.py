"""Swappable parts: one module per kind, one registry (docs/architecture.md).

Every robot, velocity loop, controller, environment and task kind is one
module holding what the package asks of it (field rules, what it derives, its
Add step, its health and analysis hooks); ``kind_of(config)`` is the one
lookup from a config object to its kind. Importing this package registers
the built-in kinds; ``register(kind)`` adds one of your own. The table itself
is :mod:`hybrid_systems.part_registry`, outside this package, so that the
modules the kinds build from can look a kind up without importing the kinds.
"""

from hybrid_systems.parts.checks import FieldChecker
from hybrid_systems.parts.kinds import (ContactMonitor, DiagramPart, EnvironmentGeometry,
                                        ControllerKind,
                                        EnvironmentKind, NullSpaceKind, PartKind, RobotKind,
                                        TaskKind, VelocityLoopKind)
from hybrid_systems.part_registry import (SLOTS, kind_of, register, registered_kinds,
                                           unregister)
from hybrid_systems.parts import (  # noqa: F401 (registers the built-in kinds)
    robots, velocity_loops, controllers, environments, tasks,
)

__all__ = ["FieldChecker", "PartKind", "EnvironmentKind", "EnvironmentGeometry",
           "DiagramPart", "ContactMonitor", "RobotKind", "VelocityLoopKind", "ControllerKind",
           "NullSpaceKind", "TaskKind", "SLOTS", "kind_of", "register",
           "unregister", "registered_kinds"]
