"""Environments the tool can touch: native Drake models and FMUs.

- :mod:`hybrid_systems.environments.native`: ``AddGuidedSpring`` (the
  paper's plate on a spring-loaded guide) and ``AddWall``, with the
  ground-truth ``ContactForceMonitor``.
- :mod:`hybrid_systems.environments.fmu`: ``FmuEnvironment``, any FMI 2.0 or
  3.0 Co-Simulation FMU acting on the TCP, and ``AddFmuEnvironment``.

See docs/environments.md for the models, the contact parameters and the
FMU mapping. The submodules are imported on use (fmpy is only needed for
FMUs).
"""

__all__ = ["native", "fmu"]
