"""Peg-in-hole environment (hybrid_systems.environments.peg_in_hole).

Geometry through Drake's own queries (the clearance is what was configured,
the peg tip is at the TCP or at the stated offset, the sensor sees the peg's
mass), and closed-loop insertions on the YuMi arm with the project's velocity
loop: straight down into a centred hole with a position-controlled reference
(no wall contact, depth reached), and onto the bottom with a force row. The rig
(``build``) is tests/rigs.py's ``build_peg_in_hole_rig``.
"""

import numpy as np
import pytest

from pydrake.systems.analysis import Simulator
from pydrake.systems.primitives import LogVectorOutput

from hybrid_systems.arm import YUMI_HOME_Q
from hybrid_systems.config import CartesianApproach, FtSensorConfig
from hybrid_systems.config import AdmittanceController
from hybrid_systems.config import PegInHole
from hybrid_systems.environments.peg_in_hole import hole_box_layout, PEG_TIP_FRAME_NAME
from hybrid_systems.errors import ConfigError

from rigs import build_peg_in_hole_rig as build
from rigs import yumi_tcp_pose as _tcp_pose


def _query(rig):
    diagram = rig["builder"].Build()
    context = diagram.CreateDefaultContext()
    sg_context = rig["scene_graph"].GetMyContextFromRoot(context)
    query = rig["scene_graph"].get_query_output_port().Eval(sg_context)
    return diagram, context, query


@pytest.mark.parametrize("clearance", [1e-4, 3e-4, 5e-4])
def test_clearance_and_tip_are_as_configured(clearance):
    cfg = PegInHole(clearance_m=clearance, gap_m=0.005)
    rig = build(cfg)
    diagram, context, query = _query(rig)
    env = rig["env"]
    inspector = query.inspector()
    # Bore side from the walls' inner faces (poses and sizes of the registered boxes).
    faces = {}
    for name in ("wall_+x", "wall_-x", "wall_+y", "wall_-y"):
        gid = env.fixture_geometry_ids[name]
        X_HB = inspector.GetPoseInFrame(gid)
        size = np.array([inspector.GetShape(gid).width(), inspector.GetShape(gid).depth(),
                         inspector.GetShape(gid).height()])
        axis = 0 if "x" in name else 1
        sign = 1.0 if "+" in name else -1.0
        faces[name] = X_HB.translation()[axis] - sign * 0.5 * size[axis]
    assert faces["wall_+x"] - faces["wall_-x"] == pytest.approx(cfg.peg_side_m + clearance, abs=1e-12)
    assert faces["wall_+y"] - faces["wall_-y"] == pytest.approx(cfg.peg_side_m + clearance, abs=1e-12)
    # Drake's signed distance between the peg and each wall: clearance / 2 when centred
    # (the peg starts above the entrance, so move it down into the bore: the wall
    # distances are then lateral).
    plant = rig["plant"]
    plant_context = plant.GetMyContextFromRoot(context)
    tip = plant.GetFrameByName(PEG_TIP_FRAME_NAME)
    X_WP = tip.CalcPoseInWorld(plant_context)
    assert X_WP.translation() == pytest.approx(rig["X_WT0"].translation(), abs=1e-12)
    assert X_WP.translation()[2] - env.X_WN.translation()[2] == pytest.approx(0.005, abs=1e-12)
    # Put the peg 10 mm into the bore by lowering the fixture instead (a welded body
    # cannot move): rebuild with the entrance 10 mm above the tip.
    cfg_in = PegInHole(clearance_m=clearance, hole_position_m=list(
        X_WP.translation() + [0.0, 0.0, 0.010]))
    rig_in = build(cfg_in)
    _, _, q_in = _query(rig_in)
    env_in = rig_in["env"]
    for name in ("wall_+x", "wall_-x", "wall_+y", "wall_-y"):
        d = q_in.ComputeSignedDistancePairClosestPoints(
            env_in.peg_geometry_id, env_in.fixture_geometry_ids[name]).distance
        # The peg's faces are parallel to the walls up to the home posture's orientation
        # error (tool x along W x within 1e-4 rad -> < 2 um over the 40 mm peg).
        assert d == pytest.approx(0.5 * clearance, abs=2e-6)


def test_tip_offset_moves_the_peg_beyond_the_tcp():
    rig = build(PegInHole(peg_tip_offset_m=0.012))
    _, context, _ = _query(rig)
    plant = rig["plant"]
    X_WP = plant.GetFrameByName(PEG_TIP_FRAME_NAME).CalcPoseInWorld(
        plant.GetMyContextFromRoot(context))
    X_WT = rig["X_WT0"]
    np.testing.assert_allclose(X_WT.inverse().multiply(X_WP.translation()), [0, 0, 0.012],
                               atol=1e-12)


def test_the_sensor_sees_the_peg():
    from hybrid_systems.sensing import WristForceTorqueSensor
    rig = build(PegInHole(peg_mass_kg=0.05))
    sensor = WristForceTorqueSensor(rig["plant"], FtSensorConfig())
    assert sensor.tool_mass_kg == pytest.approx(0.25 + 0.05, abs=1e-12)


def test_tool_tip_sphere_no_longer_collides():
    rig = build(PegInHole())
    plant, sg = rig["plant"], rig["scene_graph"]
    gripper = plant.GetBodyByName("gripper_r")
    inspector = sg.model_inspector()
    # The plant still lists the geometry, but SceneGraph no longer gives it a proximity role.
    (tip,) = plant.GetCollisionGeometriesForBody(gripper)
    assert inspector.GetProximityProperties(tip) is None


def test_chamfer_is_a_funnel_cut_into_a_flat_top_face():
    cfg = PegInHole(chamfer_width_m=0.002, chamfer_angle_deg=45.0)
    s = cfg.peg_side_m + cfg.clearance_m
    w, h = 0.002, 0.002                         # tan 45 deg = 1
    boxes = {name: (X, size) for name, X, size in hole_box_layout(cfg)}
    X, size = boxes["chamfer_+x"]
    # Corners of the inner face (local z = +size/2): from the bore edge (s/2, -h) to the
    # top face at (s/2 + w, 0).
    lo = X.multiply(np.array([-0.5 * size[0], 0.0, 0.5 * size[2]]))
    hi = X.multiply(np.array([0.5 * size[0], 0.0, 0.5 * size[2]]))
    np.testing.assert_allclose(lo, [0.5 * s, 0.0, -h], atol=1e-12)
    np.testing.assert_allclose(hi, [0.5 * s + w, 0.0, 0.0], atol=1e-12)
    # Nothing stands above the top face z = 0, and the top boxes' faces are in it.
    for name, (X_b, size_b) in boxes.items():
        corners = [X_b.multiply(0.5 * size_b * np.array([i, j, k]))
                   for i in (-1, 1) for j in (-1, 1) for k in (-1, 1)]
        assert max(c[2] for c in corners) <= 1e-12, name
    X_t, size_t = boxes["top_+x"]
    assert X_t.translation()[2] + 0.5 * size_t[2] == pytest.approx(0.0, abs=1e-15)
    assert X_t.translation()[0] - 0.5 * size_t[0] == pytest.approx(0.5 * s + w, abs=1e-15)
    # The walls start below the funnel; the -y chamfer is the +x one turned by -90 deg.
    X_w, size_w = boxes["wall_+x"]
    assert X_w.translation()[2] + 0.5 * size_w[2] == pytest.approx(-h, abs=1e-15)
    X_y, _ = boxes["chamfer_-y"]
    lo_y = X_y.multiply(np.array([-0.5 * size[0], 0.0, 0.5 * size[2]]))
    np.testing.assert_allclose(lo_y, [0.0, -0.5 * s, -h], atol=1e-12)


def test_a_peg_centred_over_the_funnel_edge_touches_the_top_face_at_its_height():
    # Drake's signed distance: the peg 1 mm above the top face with its axis 6 mm off the
    # hole's, so it spans 1..11 mm from the hole axis and overhangs the flat top beyond
    # the funnel's edge at s/2 + w = 7.15 mm: 1 mm to the top box.
    p_tip = _tcp_pose(YUMI_HOME_Q).translation()
    cfg = PegInHole(chamfer_width_m=0.002, hole_position_m=list(p_tip + [-0.006, 0.0, -0.001]))
    rig = build(cfg)
    _, _, query = _query(rig)
    env = rig["env"]
    d = query.ComputeSignedDistancePairClosestPoints(
        env.peg_geometry_id, env.fixture_geometry_ids["top_+x"]).distance
    assert d == pytest.approx(0.001, abs=2e-6)


def test_pose_error_moves_and_tilts_the_fixture():
    cfg = PegInHole(lateral_offset_m=[0.001, -0.002], tilt_rad=[0.01, 0.0])
    env = build(cfg)["env"]
    np.testing.assert_allclose(env.X_WN.inverse().multiply(env.X_WH.translation()),
                               [0.001, -0.002, 0.0], atol=1e-15)
    z_H = env.X_WH.rotation().matrix()[:, 2]
    assert np.arccos(z_H[2]) == pytest.approx(0.01, abs=1e-12)


@pytest.mark.parametrize("field, value", [("clearance_m", 0.0), ("contact_model", "mesh"),
                                          ("chamfer_angle_deg", 90.0), ("peg_side_m", -1.0),
                                          ("chamfer_width_m", 0.011), ("hole_depth_m", 0.0005)])
def test_bad_config(field, value):
    cfg = PegInHole(chamfer_width_m=0.001)
    setattr(cfg, field, value)
    with pytest.raises(ConfigError, match=f"environment.{field}"):
        build(cfg)


def test_hydroelastic_margin_must_stay_below_the_clearance():
    with pytest.raises(ConfigError, match="hydroelastic_margin_m"):
        build(PegInHole(contact_model="hydroelastic", clearance_m=1e-4, hydroelastic_margin_m=3e-5))


def _insert(cfg, *, controller_config, reference, duration_s, selection=None,
            desired_wrench=None):
    rig = build(cfg, controller_config=controller_config, reference=reference,
                selection=selection, desired_wrench=desired_wrench)
    builder, plant, env = rig["builder"], rig["plant"], rig["env"]
    monitor = env.AddContactForceMonitor(builder=builder, plant=plant)
    f_log = LogVectorOutput(monitor.GetOutputPort("F_contact_W"), builder, 0.004)
    s_log = LogVectorOutput(rig["arm"].state, builder, 0.004)
    diagram = builder.Build()
    simulator = Simulator(diagram)
    context = simulator.get_context()
    depths, penetrations = [], []
    plant_context = plant.GetMyContextFromRoot(context)
    t = 0.0
    while t < duration_s - 1e-9:
        t = min(t + 0.004, duration_s)
        simulator.AdvanceTo(t)
        depths.append(env.insertion_depth_m(plant, plant_context))
        results = plant.get_contact_results_output_port().Eval(plant_context)
        deepest = 0.0
        for i in range(results.num_point_pair_contacts()):
            deepest = max(deepest, results.point_pair_contact_info(i).point_pair().depth)
        penetrations.append(deepest)
    return dict(depth=np.array(depths), penetration=np.array(penetrations),
                force=f_log.FindLog(context).data().T, rig=rig, context=context)


def test_centred_straight_insertion_reaches_depth_without_touching_the_walls():
    """Position-controlled straight descent (the admittance system with all rows position,
    i.e. q'_r = K_P J^+ x_e) at 20 mm/s from 5 mm above the entrance to 1 mm above the
    bottom of a 20 mm bore with 0.1 mm clearance (50 um per side)."""
    cfg = PegInHole(clearance_m=1e-4, hole_depth_m=0.020, gap_m=0.005)
    reference = CartesianApproach(speed_m_per_s=0.02, distance_m=0.005 + 0.019)
    ctrl = AdmittanceController(selected_axes=[])
    run = _insert(cfg, controller_config=ctrl, reference=reference, duration_s=2.0)
    assert run["depth"][-1] == pytest.approx(0.019, abs=2e-4)
    # Penetration beyond a fraction of the clearance per side: none at all (no contact).
    assert run["penetration"].max() < 0.1 * 0.5 * cfg.clearance_m
    assert np.abs(run["force"]).max() < 0.05


def test_pressing_on_the_bottom_gives_the_contact_law():
    """The peg starts in the bore 0.2 mm above the bottom; z is a force row with
    f_d = -5 N, designed (docs/compliance_controllers.md) for the bottom's contact
    stiffness k = 1e5 N/m at Ts = 4 ms for a damping ratio 0.7. The point contact
    carries 5 N at the penetration 5 N / k = 50 um."""
    from hybrid_systems.control.compliance_laws import design_admittance_damping
    k = 1.0e5
    B = design_admittance_damping(mass_kg=1.0, env_stiffness_N_per_m=k, time_constant_s=0.03,
                                  damping_ratio=0.7, period_s=0.004)
    p_tip = _tcp_pose(YUMI_HOME_Q).translation()
    depth = 0.010
    cfg = PegInHole(clearance_m=3e-4, hole_depth_m=depth, contact_stiffness_N_per_m=k,
                    hole_position_m=list(p_tip + [0.0, 0.0, depth - 2e-4]))
    ctrl = AdmittanceController(period_s=0.004, selected_axes=["x", "y"],
                                damping_N_s_per_m=[B, B, B])
    run = _insert(cfg, controller_config=ctrl, reference=None, duration_s=1.5,
                  selection=[0, 0, 0, 0, 0, 1.0], desired_wrench=[0, 0, 0, 0, 0, -5.0])
    assert run["depth"][-1] == pytest.approx(depth + 5.0 / k, abs=5e-6)
    f = run["force"][-1]
    assert f[2] == pytest.approx(-5.0, abs=0.05)
    assert run["penetration"][-1] == pytest.approx(5.0 / k, rel=0.05)
    # Designed (0.7): the force overshoots f_d by less than the 2nd-order value 4.6 % + 5 %.
    assert run["force"][:, 2].min() > -5.0 * 1.10


def test_hydroelastic_peg_on_the_bottom():
    """The bottom test with the hydroelastic option (compliant peg, rigid fixture, 10 um
    margin): the force settles at f_d and the tip face's effective stiffness is about
    E A / (a / 2) = 5e6 * 1e-4 / 5e-3 = 1e5 N/m (checked within a factor 1.5: the
    pressure field of a box is not exactly linear in the depth of a face)."""
    from hybrid_systems.control.compliance_laws import design_admittance_damping
    B = design_admittance_damping(mass_kg=1.0, env_stiffness_N_per_m=1e5, time_constant_s=0.03,
                                  damping_ratio=0.7, period_s=0.004)
    p_tip = _tcp_pose(YUMI_HOME_Q).translation()
    depth = 0.010
    cfg = PegInHole(clearance_m=3e-4, hole_depth_m=depth, contact_model="hydroelastic",
                    hole_position_m=list(p_tip + [0.0, 0.0, depth - 2e-4]))
    ctrl = AdmittanceController(period_s=0.004, selected_axes=["x", "y"],
                                damping_N_s_per_m=[B, B, B])
    run = _insert(cfg, controller_config=ctrl, reference=None, duration_s=1.5,
                  selection=[0, 0, 0, 0, 0, 1.0], desired_wrench=[0, 0, 0, 0, 0, -5.0])
    assert run["rig"]["env"].contact_model == "hydroelastic"
    assert run["force"][-1][2] == pytest.approx(-5.0, abs=0.05)
    sink = run["depth"][-1] - depth
    assert 5.0 / 1.5e5 < sink < 1.5 * 5.0 / 1e5
