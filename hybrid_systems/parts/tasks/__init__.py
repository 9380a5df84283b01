"""The built-in task kinds (importing this registers them)."""

from hybrid_systems.parts.tasks import assembly  # noqa: F401 (registers its kind)
