"""The built-in robot kinds, one module each (importing this registers them)."""

from hybrid_systems.parts.robots import (  # noqa: F401 (each import registers its kind)
    yumi_right_arm, planar_arm, serial_arm,
)
