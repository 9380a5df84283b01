"""The built-in velocity-loop kinds, one module each (importing this registers them)."""

from hybrid_systems.parts.velocity_loops import ideal, pi  # noqa: F401 (each registers its kind)
