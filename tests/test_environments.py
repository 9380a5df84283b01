"""Native environments: guided spring and wall, against hand-derived statics.

The test rig is a tool body named like the arm's gripper (``gripper_r``) with
the 5 mm ``tool_tip`` sphere and a ``tcp`` frame at its lowest point, on a
prismatic joint whose position is prescribed by a stiff implicit PD servo
(SAP) with gravity feed-forward. ``build_tool_rig`` (tests/rigs.py) is
shared with test_fmu_environment.py.
"""

import numpy as np
import pytest

from pydrake.geometry import ProximityProperties, Sphere
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.multibody.plant import AddMultibodyPlant
from pydrake.multibody.tree import SpatialInertia
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import LogVectorOutput

from hybrid_systems.config import GuidedSpring, Wall, default_plant_config
from hybrid_systems.environments.native import (
    ContactForceMonitor,
    AddGuidedSpring,
    AddWall,
    sap_relaxation_time_s,
)
from hybrid_systems.errors import ConfigError, DimensionError

from rigs import SERVO_STIFFNESS_N_PER_M, TIP_RADIUS_M, build_tool_rig


def _run(rig, duration_s, *, log_period_s=1e-3):
    monitor = rig["environment"].AddContactForceMonitor(builder=rig["builder"],
                                                        plant=rig["plant"])
    logger = LogVectorOutput(monitor.GetOutputPort("F_contact_W"), rig["builder"], log_period_s)
    diagram = rig["builder"].Build()
    simulator = Simulator(diagram)
    simulator.AdvanceTo(duration_s)
    context = simulator.get_context()
    return dict(simulator=simulator, diagram=diagram, log=logger.FindLog(context),
                plant_context=rig["plant"].GetMyContextFromRoot(context), monitor=monitor)


def _guided(**kwargs):
    return GuidedSpring(surface_position_m=[0.0, 0.0, 0.0], **kwargs)


@pytest.mark.parametrize("approximation", ["sap", "lagged"])
def test_guided_spring_static_force_is_K_e_times_compression(approximation):
    config = _guided()
    depth = 0.010
    rig = build_tool_rig([0.0, 0.1, 0.6, 1.0], [0.002, 0.002, -depth, -depth],
                         add_environment=lambda p, s: AddGuidedSpring(
                             plant=p, config=config, scene_graph=s),
                         approximation=approximation)
    out = _run(rig, 1.0)
    env, plant_context = rig["environment"], out["plant_context"]
    force = out["log"].data()[:, -1]
    compression = env.compression_m(rig["plant"], plant_context)
    k_e, k_c = config.stiffness_N_per_m, config.contact_stiffness_N_per_m
    # Pressing down: the tool pushes the plate along -z.
    assert force[2] < 0 and abs(force[0]) < 1e-9 and abs(force[1]) < 1e-9
    assert -force[2] == pytest.approx(k_e * compression, rel=0.02)
    # Second way: the contact spring carries the same force over the
    # penetration = tool depth - compression (the servo's own deflection
    # is in the measured tool position).
    tcp_height = rig["joint"].get_translation(plant_context) - TIP_RADIUS_M
    penetration = -tcp_height - compression
    assert -force[2] == pytest.approx(k_c * penetration, rel=0.02)
    # Hand derivation: springs in series, compression = d k_c / (k_c + K_e)
    # with d the tool depth (the servo deflection F / K_servo is 1e-5 m).
    assert compression == pytest.approx(-tcp_height * k_c / (k_c + k_e), rel=1e-3)


def test_guided_spring_rests_at_its_surface_under_gravity():
    config = _guided(plate_mass_kg=0.5)  # heavy plate: sag m g / K_e would be 4.9 mm
    rig = build_tool_rig([0.0, 1.0], [0.05, 0.05], add_environment=lambda p, s: AddGuidedSpring(
        plant=p, config=config, scene_graph=s))
    out = _run(rig, 0.5)
    env = rig["environment"]
    g = 9.81
    assert env.spring_nominal_position_m == pytest.approx(config.plate_mass_kg * g
                                                          / config.stiffness_N_per_m, rel=1e-3)
    plant = rig["plant"]
    assert abs(env.joint.get_translation(out["plant_context"])) < 1e-6
    assert abs(env.joint.get_translation_rate(out["plant_context"])) < 1e-6
    # Drake's own generalized forces: spring + gravity cancel at q = 0.
    context = plant.CreateDefaultContext()
    forces = plant.CalcGravityGeneralizedForces(context)
    from pydrake.multibody.tree import MultibodyForces
    spring_forces = MultibodyForces(plant)
    plant.CalcForceElementsContribution(context, spring_forces)
    index = env.joint.velocity_start()
    assert forces[index] + spring_forces.generalized_forces()[index] == pytest.approx(0.0,
                                                                                     abs=1e-9)
    np.testing.assert_allclose(out["log"].data()[:, -1], 0.0)


def test_guided_spring_travel_limit_holds_the_plate():
    config = _guided(travel_m=0.005)
    rig = build_tool_rig([0.0, 0.1, 0.5, 0.8], [0.002, 0.002, -0.008, -0.008],
                         add_environment=lambda p, s: AddGuidedSpring(
                             plant=p, config=config, scene_graph=s))
    out = _run(rig, 0.8)
    q = rig["environment"].joint.get_translation(out["plant_context"])
    # At the end stop (SAP's limit constraint is compliant: sub-mm overshoot).
    assert q == pytest.approx(-config.travel_m, abs=2e-4)
    # Past the stop the force exceeds what the spring alone can hold.
    assert -out["log"].data()[2, -1] > 1.5 * config.stiffness_N_per_m * config.travel_m


@pytest.mark.parametrize("stiffness", [1.0e4, 1.0e6])
def test_wall_static_force_is_stiffness_times_penetration(stiffness):
    config = Wall(surface_position_m=[0.0, 0.0, 0.0], contact_stiffness_N_per_m=stiffness)
    depth = 0.2e-3
    rig = build_tool_rig([0.0, 0.1, 0.3, 0.6], [0.001, 0.001, -depth, -depth],
                         add_environment=lambda p, s: AddWall(plant=p, config=config,
                                                              scene_graph=s))
    out = _run(rig, 0.6)
    force = out["log"].data()[:, -1]
    penetration = -(rig["joint"].get_translation(out["plant_context"]) - TIP_RADIUS_M)
    # Tolerance 0.5 %: static, so only the solver's convergence remains.
    assert -force[2] == pytest.approx(stiffness * penetration, rel=5e-3)
    # Second way: the servo and the wall in series set the penetration.
    assert penetration == pytest.approx(depth * SERVO_STIFFNESS_N_PER_M
                                        / (SERVO_STIFFNESS_N_PER_M + stiffness), rel=5e-3)
    # Drake's contact result reports the same penetration depth.
    results = rig["plant"].get_contact_results_output_port().Eval(out["plant_context"])
    assert results.num_point_pair_contacts() == 1
    assert results.point_pair_contact_info(0).point_pair().depth == pytest.approx(
        penetration, rel=1e-6)


def test_tilted_wall_pushes_back_along_its_normal():
    normal = np.array([1.0, 0.0, 1.0]) / np.sqrt(2.0)
    config = Wall(normal=list(normal), gap_m=0.001, contact_stiffness_N_per_m=1.0e5,
                  contact_damping_N_s_per_m=0.0)
    X_WT0 = RigidTransform([0.1, 0.0, 0.2])
    depth = 0.1e-3
    # The tool slides along the normal; its coordinate is 0 at the surface
    # (gap_m = 1 mm from the TCP of X_WT0), so it starts at X_WT0.
    rig = build_tool_rig([0.0, 0.05, 0.3, 0.5], [0.001, 0.001, -depth, -depth], axis=normal,
                         start_W=X_WT0.translation() - 0.001 * normal,
                         add_environment=lambda p, s: AddWall(plant=p, config=config,
                                                              X_WT0=X_WT0, scene_graph=s))
    env = rig["environment"]
    np.testing.assert_allclose(env.surface_position_W, X_WT0.translation() - 0.001 * normal)
    out = _run(rig, 0.5)
    force = out["log"].data()[:, -1]
    penetration = -(rig["joint"].get_translation(out["plant_context"]) - TIP_RADIUS_M)
    np.testing.assert_allclose(force, -1.0e5 * penetration * normal, rtol=5e-3, atol=1e-6)


def test_contact_monitor_is_zero_without_contact_and_needs_a_finalized_plant():
    config = _guided()
    rig = build_tool_rig([0.0, 1.0], [0.01, 0.01], add_environment=lambda p, s: AddGuidedSpring(
        plant=p, config=config, scene_graph=s))
    out = _run(rig, 0.05)
    np.testing.assert_array_equal(out["log"].data(), 0.0)
    from pydrake.multibody.plant import MultibodyPlant
    with pytest.raises(ConfigError, match="finalized"):
        ContactForceMonitor(plant=MultibodyPlant(0.001))
    with pytest.raises(ConfigError, match="no body named"):
        ContactForceMonitor(plant=rig["plant"], tool_body_name="nope")


def test_surface_below_the_initial_tcp_by_the_gap():
    X_WT0 = RigidTransform(RotationMatrix.MakeXRotation(np.pi), [0.38, -0.2, 0.18])
    config = GuidedSpring(gap_m=0.004)
    rig = build_tool_rig([0.0, 1.0], [0.05, 0.05], add_environment=lambda p, s: AddGuidedSpring(
        plant=p, config=config, X_WT0=X_WT0, scene_graph=s))
    np.testing.assert_allclose(rig["environment"].surface_position_W, [0.38, -0.2, 0.176])
    # The plate's top face (body origin) is at the surface at rest.
    plant = rig["plant"]
    X_WP = plant.EvalBodyPoseInWorld(plant.CreateDefaultContext(), rig["environment"].body)
    np.testing.assert_allclose(X_WP.translation(), [0.38, -0.2, 0.176], atol=1e-12)


def test_sap_relaxation_time_matches_hunt_crossley_damping_at_the_reference_force():
    k, d, f = 1.0e5, 0.5, 15.0
    tau = sap_relaxation_time_s(contact_stiffness_N_per_m=k, dissipation_s_per_m=d,
                                reference_force_N=f)
    # Hunt-Crossley damping at force f: d f; Kelvin-Voigt: k tau.
    assert k * tau == pytest.approx(d * f)


def _plant_with_tool():
    builder = DiagramBuilder()
    plant, scene_graph = AddMultibodyPlant(default_plant_config(), builder)
    body = plant.AddRigidBody("gripper_r", plant.AddModelInstance("t"),
                              SpatialInertia.SolidSphereWithMass(1.0, TIP_RADIUS_M))
    plant.RegisterCollisionGeometry(body, RigidTransform(), Sphere(TIP_RADIUS_M), "tool_tip",
                                    ProximityProperties())
    return plant, scene_graph


def test_bad_configs_raise_typed_errors():
    plant, scene_graph = _plant_with_tool()
    with pytest.raises(ConfigError, match="scene_graph"):
        AddGuidedSpring(plant=plant, config=_guided())
    with pytest.raises(ConfigError, match="X_WT0"):
        AddGuidedSpring(plant=plant, config=GuidedSpring(), scene_graph=scene_graph)
    with pytest.raises(ConfigError, match="stiffness_N_per_m"):
        AddGuidedSpring(plant=plant, config=_guided(stiffness_N_per_m=0.0),
                        scene_graph=scene_graph)
    with pytest.raises(ConfigError, match="plate_size_m"):
        AddGuidedSpring(plant=plant, config=_guided(plate_size_m=[0.1, 0.1, 0.0]),
                        scene_graph=scene_graph)
    with pytest.raises(DimensionError, match="surface_position_m"):
        AddGuidedSpring(plant=plant, config=GuidedSpring(surface_position_m=[0.0, 0.0]),
                        scene_graph=scene_graph)
    with pytest.raises(ConfigError, match="normal"):
        AddWall(plant=plant, config=Wall(surface_position_m=[0, 0, 0], normal=[0, 0, 0]),
                scene_graph=scene_graph)
    with pytest.raises(ConfigError, match="tool_geometry_name") as info:
        AddWall(plant=plant, config=Wall(surface_position_m=[0, 0, 0]), scene_graph=scene_graph,
                tool_geometry_name="tip")
    assert "tool_tip" in str(info.value)  # lists the body's geometries
    with pytest.raises(ConfigError, match="GuidedSpring"):
        AddGuidedSpring(plant=plant, config=Wall(), scene_graph=scene_graph)
    plant.Finalize()
    with pytest.raises(ConfigError, match="before plant.Finalize"):
        AddWall(plant=plant, config=Wall(surface_position_m=[0, 0, 0]), scene_graph=scene_graph)
