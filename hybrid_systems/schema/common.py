"""Facts every part of the schema shares: direction names, the default T_VR."""

from dataclasses import field

__all__ = ["DIRECTION_NAMES", "DEFAULT_T_VR_S", "UNEQUAL_T_VR_SPREAD_S"]

#: Names of the 6 Cartesian directions, in Drake's spatial-vector order.
DIRECTION_NAMES = ("rx", "ry", "rz", "x", "y", "z")

#: Default equivalent time constant of every joint's velocity loop, s.
DEFAULT_T_VR_S = 0.03

#: The assumed unequal joint dynamics of the studies (an assumption, not a
#: figure of the YuMi): T_VR,i = 0.03 s * 2^(1 - i/3) for joints i = 0..6, a
#: geometric spread from 2x at the base (heavier, slower joints) to 0.5x at
#: the wrist. Used wherever a study says "unequal T_VR".
UNEQUAL_T_VR_SPREAD_S = tuple(DEFAULT_T_VR_S * 2.0 ** (1.0 - i / 3.0) for i in range(7))


def _seven(value):
    return field(default_factory=lambda: [value] * 7)


def _three_(value):
    return field(default_factory=lambda: [value] * 3)
