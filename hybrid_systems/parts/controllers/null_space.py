"""The null-space input kinds of ``controller.null_space`` (zeta of (I - J^+ J) zeta).

The laws are in ``control.systems`` (``null_space_velocity``); these kinds
hold their field rules and the posture a PostureNullSpace names.
"""

from hybrid_systems.config import JointLimitNullSpace, NoNullSpace, PostureNullSpace
from hybrid_systems.parts.kinds import NullSpaceKind
from hybrid_systems.part_registry import kind_of, register

__all__ = ["NoNullSpaceKind", "PostureNullSpaceKind", "JointLimitNullSpaceKind"]


class NoNullSpaceKind(NullSpaceKind):
    """zeta = 0 (the paper's experiment)."""

    config = NoNullSpace
    mode = "none"


class PostureNullSpaceKind(NullSpaceKind):
    """zeta = gain (q_rest - q)."""

    config = PostureNullSpace
    mode = "posture"

    def validate(self, ns, scenario, c, scenario_dir):
        n = kind_of(scenario.robot).num_joints(scenario.robot)
        c.vector("q_rest_rad", ns.q_rest_rad, length=n, allow_none=True)
        c.number("gain_per_s", ns.gain_per_s, low=0.0, low_open=True)

    def postures(self, ns):
        return [] if ns.q_rest_rad is None else [("q_rest_rad", ns.q_rest_rad)]


class JointLimitNullSpaceKind(NullSpaceKind):
    """zeta pushes joints away from their limits inside an activation margin."""

    config = JointLimitNullSpace
    mode = "joint_limit"

    def validate(self, ns, scenario, c, scenario_dir):
        c.number("margin_rad", ns.margin_rad, low=0.0, low_open=True)
        c.number("gain_per_s", ns.gain_per_s, low=0.0, low_open=True)


for _kind in (NoNullSpaceKind(), PostureNullSpaceKind(), JointLimitNullSpaceKind()):
    register(_kind)
