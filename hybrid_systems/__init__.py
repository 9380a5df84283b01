"""Velocity-based hybrid force/motion control for redundant manipulators in Drake.

Implements Listmann, Hans and Wahrburg, "Compliance Control for Robust Assembly
with Redundant Manipulators" (ABB): the classical and the modified hybrid
scheme of its Fig. 1, the velocity-controlled arm of its eq. (6), the
environments of its experiment (natively in Drake and as FMUs), and its
stability analysis and gain design.
"""

__version__ = "0.1.0"
