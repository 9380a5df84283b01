"""Which directions of a scenario are force-controlled (the rows a gain design sizes).

One function, read by validation (the gain design's lengths), resolution
(the design itself) and the analysis: the contact switch's directions, or,
with a task, the force rows its kind drives.
"""

from hybrid_systems import config as cfg
from hybrid_systems.part_registry import kind_of

__all__ = ["force_directions"]


def force_directions(scenario: cfg.Scenario) -> list:
    """The directions a gain design sizes: the contact switch's, or with a task
    its translational force rows (the compliant x / y it names, then z), x, y, z order."""
    if scenario.task is None:
        return list(scenario.contact_switch.directions)
    return kind_of(scenario.task).force_directions(scenario.task)
