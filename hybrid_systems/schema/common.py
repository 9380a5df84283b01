"""Facts every part of the schema shares: direction names, the default T_VR."""

from dataclasses import field

__all__ = ["DIRECTION_NAMES", "DEFAULT_T_VR_S"]

#: Names of the 6 Cartesian directions, in Drake's spatial-vector order.
DIRECTION_NAMES = ("rx", "ry", "rz", "x", "y", "z")

#: Default equivalent time constant of every joint's velocity loop, s.
DEFAULT_T_VR_S = 0.03


def _seven(value):
    return field(default_factory=lambda: [value] * 7)


def _three_(value):
    return field(default_factory=lambda: [value] * 3)
