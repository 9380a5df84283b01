"""The built-in environment kinds, one module each (importing this registers them)."""

from hybrid_systems.parts.environments import (  # noqa: F401 (each import registers its kind)
    guided_spring, wall, fmu_environment, no_environment, peg_in_hole,
)
