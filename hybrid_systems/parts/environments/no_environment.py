"""The ``!NoEnvironment`` kind: free motion, nothing to touch."""

from hybrid_systems.config import NoEnvironment
from hybrid_systems.parts.kinds import EnvironmentKind
from hybrid_systems.part_registry import register

__all__ = ["NoEnvironmentKind", "KIND"]


class NoEnvironmentKind(EnvironmentKind):
    """Nothing in the plant, no contact, no stiffness: every hook's default."""

    config = NoEnvironment
    free_motion = True


KIND = register(NoEnvironmentKind())
