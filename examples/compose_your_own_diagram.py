"""Compose the project's parts into a Drake diagram of your own (no scenario file).

What an integrator does with the public entry points, in build order:

1. a discrete plant with the YuMi right arm;
2. an environment placed from the TCP pose BEFORE Finalize() (``yumi_tcp_pose``):
   a wall box of your own whose contact has exactly the stiffness you set
   (``tool_tip_contact_properties`` on both sides of the pair);
3. the joint servos (before Finalize), then the velocity loop (after);
4. the wrist F/T sensor, the hybrid controller with its contact switch and
   reference, with D designed on your own plant and context
   (``design_force_damping_at``);
5. simulate and read the contact force.

The builders look each config's kind up in the part registry
(``hybrid_systems.part_registry``); importing ``hybrid_systems.parts``
registers the built-in kinds (the scenario loader and the station do it too).

Run: ``python3 examples/compose_your_own_diagram.py [--duration 1.5]``. It
prints one line ``final_force_z_N=... switch_time_s=... designed_D=...`` that
tests/test_examples.py checks.
"""

import argparse

import numpy as np

from pydrake.geometry import Box
from pydrake.math import RigidTransform
from pydrake.multibody.plant import AddMultibodyPlant, MultibodyPlantConfig
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder

import hybrid_systems.parts  # noqa: F401 (registers the built-in kinds the builders look up)
from hybrid_systems import config as cfg
from hybrid_systems.analysis.design import design_force_damping_at
from hybrid_systems.arm import YUMI_HOME_Q, add_yumi_right_arm, yumi_tcp_pose
from hybrid_systems.control.systems import AddHybridController, ConnectHybridController
from hybrid_systems.environments.native import (SetToolTipContactProperties,
                                                tool_tip_contact_properties)
from hybrid_systems.sensing import AddWristForceTorqueSensor
from hybrid_systems.velocity_loop import AddVelocityControlledArm, ConfigureArmServos

WALL_STIFFNESS_N_PER_M = 2000.0
WALL_DAMPING_N_S_PER_M = 20.0
GAP_M = 0.004


def build(duration_s):
    builder = DiagramBuilder()
    plant, scene_graph = AddMultibodyPlant(
        MultibodyPlantConfig(time_step=0.001, discrete_contact_approximation="sap"), builder)
    arm = add_yumi_right_arm(plant)
    q0 = np.array(YUMI_HOME_Q)
    for joint, value in zip([plant.get_joint(j) for j in plant.GetJointIndices(arm)
                             if plant.get_joint(j).num_positions() == 1], q0):
        joint.set_default_positions([float(value)])

    # An environment of your own, placed under the TCP before Finalize().
    X_WT0 = yumi_tcp_pose(q0)
    props = tool_tip_contact_properties(stiffness_N_per_m=WALL_STIFFNESS_N_PER_M,
                                        damping_N_s_per_m=WALL_DAMPING_N_S_PER_M,
                                        friction_coefficient=0.3, reference_force_N=2.0)
    SetToolTipContactProperties(plant=plant, scene_graph=scene_graph, properties=props)
    face = X_WT0.translation() - [0.0, 0.0, GAP_M]
    plant.RegisterCollisionGeometry(plant.world_body(),
                                    RigidTransform(face - [0.0, 0.0, 0.01]),
                                    Box(0.2, 0.2, 0.02), "my_wall", props)

    loop_config = cfg.IdealVelocityLoop()
    # The servos are set up before Finalize() (their gains come from the arm's
    # joint inertia at q0, evaluated on the arm's model file).
    ConfigureArmServos(plant=plant, model_instance=arm, config=loop_config, q0=q0)
    plant.Finalize()
    loop = AddVelocityControlledArm(builder=builder, plant=plant, model_instance=arm,
                                    config=loop_config, q0=q0)

    # D for a damping ratio of 1 at Ts, designed on this plant at q0.
    plant_context = plant.CreateDefaultContext()
    design = design_force_damping_at(
        plant, plant_context, model_instance=arm, time_constants_s=loop_config.time_constants_s,
        stiffness_N_per_m=[WALL_STIFFNESS_N_PER_M], damping_ratio=[1.0],
        force_directions=["z"], period_s=0.04)
    controller_config = cfg.ModifiedHybridController(
        damping_N_s_per_m=[40.0, 40.0, float(design.D_N_s_per_m[0])])
    sensor = AddWristForceTorqueSensor(builder=builder, plant=plant, config=cfg.FtSensorConfig(),
                                       model_instance=arm)
    parts = AddHybridController(
        builder=builder, plant=plant, model_instance=arm, controller_config=controller_config,
        switch_config=cfg.ContactSwitchConfig(), reference_config=cfg.CartesianApproach(
            speed_m_per_s=0.02, distance_m=0.008),
        time_constants_s=loop_config.time_constants_s, q0=q0)
    ConnectHybridController(builder=builder, systems=parts, estimated_state=loop.state,
                            F_TCP_W_measured=sensor.GetOutputPort("F_TCP_W_measured"),
                            velocity_command=loop.velocity_command)
    diagram = builder.Build()
    simulator = Simulator(diagram)
    simulator.AdvanceTo(duration_s)
    context = simulator.get_context()
    force = sensor.GetOutputPort("F_TCP_W_measured").Eval(
        sensor.GetMyContextFromRoot(context))
    switch_time = parts.switch.latched_switch_time(context)
    return force, switch_time, float(design.D_N_s_per_m[0])


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=1.5, help="simulated time, s")
    args = parser.parse_args(argv)
    force, switch_time, D = build(args.duration)
    print(f"final_force_z_N={force[5]:.6g} switch_time_s={switch_time:.6g} designed_D={D:.6g}")


if __name__ == "__main__":
    main()
