"""A planar serial arm built in code: the paper's footnote example, and a second
robot that shows the systems are not tied to the YuMi arm.

Joints turn about W z; link i is a slender rod along its joint frame's x axis;
the TCP frame sits at the tip of the last link. Gravity acts along -W z, so it
does no work in the plane of motion.
"""

import numpy as np
from pydrake.geometry import Cylinder
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.multibody.tree import (FixedOffsetFrame, RevoluteJoint, RotationalInertia,
                                    SpatialInertia, UnitInertia)

from hybrid_systems.errors import ConfigError

__all__ = ["add_planar_arm", "PLANAR_TCP_FRAME_NAME"]

PLANAR_TCP_FRAME_NAME = "tcp"


def add_planar_arm(plant, *, link_lengths_m, link_masses_kg, model_name="planar_arm",
                   effort_limit_N_m=200.0):
    """Adds a planar arm to an unfinalized plant; returns its ModelInstanceIndex."""
    lengths = [float(v) for v in link_lengths_m]
    masses = [float(v) for v in link_masses_kg]
    if len(lengths) < 2 or len(masses) != len(lengths):
        raise ConfigError("needs >= 2 links and one mass per link", field="robot",
                          value={"link_lengths_m": lengths, "link_masses_kg": masses})
    if min(lengths) <= 0 or min(masses) <= 0:
        raise ConfigError("link lengths and masses must be > 0", field="robot",
                          value={"link_lengths_m": lengths, "link_masses_kg": masses})
    instance = plant.AddModelInstance(model_name)
    parent = plant.world_frame()
    X_PJ = RigidTransform()
    body = None
    for i, (length, mass) in enumerate(zip(lengths, masses)):
        # Slender rod along x, centre of mass at its middle.
        G = UnitInertia.SolidCylinder(0.02, length, [1.0, 0.0, 0.0])
        M = SpatialInertia.MakeFromCentralInertia(
            mass, [length / 2, 0.0, 0.0], RotationalInertia(
                G.get_moments()[0] * mass, G.get_moments()[1] * mass, G.get_moments()[2] * mass))
        body = plant.AddRigidBody(f"link_{i + 1}", instance, M)
        if plant.geometry_source_is_registered():
            # Drake's cylinders lie along z: turn this one onto the link's x axis.
            X_BV = RigidTransform(RotationMatrix.MakeYRotation(np.pi / 2), [length / 2, 0.0, 0.0])
            plant.RegisterVisualGeometry(body, X_BV, Cylinder(0.015, length),
                                         f"link_{i + 1}_visual", [0.9, 0.6, 0.2, 1.0])
        frame_on_parent = parent if i == 0 else plant.AddFrame(FixedOffsetFrame(
            f"joint_{i + 1}_parent", parent, X_PJ))
        joint = plant.AddJoint(RevoluteJoint(f"joint_{i + 1}", frame_on_parent,
                                             body.body_frame(), [0.0, 0.0, 1.0]))
        joint.set_position_limits([-np.pi], [np.pi])
        joint.set_velocity_limits([-6.0], [6.0])
        plant.AddJointActuator(f"joint_{i + 1}_motor", joint, effort_limit_N_m)
        parent = body.body_frame()
        X_PJ = RigidTransform([length, 0.0, 0.0])
    plant.AddFrame(FixedOffsetFrame(PLANAR_TCP_FRAME_NAME, body.body_frame(),
                                    RigidTransform([lengths[-1], 0.0, 0.0])))
    return instance
