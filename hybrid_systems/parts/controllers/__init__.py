"""The built-in controller kinds and null-space inputs, one module each
(importing this registers them)."""

from hybrid_systems.parts.controllers import (  # noqa: F401 (each import registers its kind)
    modified, classical, decoupled, admittance, impedance, null_space,
)
