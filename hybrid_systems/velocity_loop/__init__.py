"""The velocity-controlled manipulator of eq. (6): T_VR q'' + q' = q'_r.

Two kinds, chosen by the config class (see docs/velocity_loop.md):

``IdealVelocityLoop``
    The paper's model, exactly. A discrete LinearSystem integrates the lag at
    the plant step (exact zero-order hold of the velocity); its next state
    [q_ref; q'_ref] is the desired state of the plant's implicit joint PD,
    whose gains are stiff (servo bandwidth ``SERVO_BANDWIDTH_FACTOR / T_VR``),
    so the joints follow the lag up to a tiny tracking error, also under load.

``PiVelocityLoop``
    A decentralized PI velocity controller per joint on the geared arm,
    realised by the same implicit PD: desired state [q0 + integral of q'_r;
    q'_r], Kd = proportional velocity gain, Kp = integral gain, designed from
    the joint inertia (reflected rotor inertia included) at the nominal posture
    so that each loop approximates the lag of time constant T_VR,i.

Both kinds add the gravity torque -tau_g(q) as feed-forward (Drake's C++
``InverseDynamics`` in gravity-compensation mode), so a freshly created
context with the plant at q0 is at rest. Everything that runs at the plant
rate is a Drake C++ system; no Python LeafSystem is evaluated per step.

Modules:

- :mod:`~hybrid_systems.velocity_loop.design`: pure NumPy/SciPy (validation,
  lag discretization, servo and PI gain design, PI step response, fitting);
- :mod:`~hybrid_systems.velocity_loop.systems`: Drake wiring
  (``ConfigureArmServos``, ``AddVelocityControlledArm``, ``make_arm_rig``) and
  the arm's shared joint facts (``joint_inertia_diagonal``,
  ``actuator_permutation``, ``set_consistent_arm_state``);
- :mod:`~hybrid_systems.velocity_loop.identification`: ``identify_velocity_loop``.

Every public name is re-exported here: ``from hybrid_systems.velocity_loop
import X`` works for all of them.
"""

from hybrid_systems.velocity_loop import design, identification, systems
from hybrid_systems.velocity_loop.design import *  # noqa: F401,F403
from hybrid_systems.velocity_loop.identification import *  # noqa: F401,F403
from hybrid_systems.velocity_loop.systems import *  # noqa: F401,F403

__all__ = design.__all__ + systems.__all__ + identification.__all__
