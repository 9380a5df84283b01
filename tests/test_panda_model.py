"""The Franka Panda model against an independent product of the shared modified-DH table."""

import numpy as np
import pytest

from pydrake.multibody.tree import JacobianWrtVariable

from hybrid_systems.serial_arm import PANDA_HOME_Q, PANDA_READY_Q, franka_panda_config, load_serial_arm

PI = np.pi
# The table of /work/shared/reference/franka_panda.md: a_{i-1}, d_i, alpha_{i-1}.
DH = [(0, 0.333, 0), (0, 0, -PI / 2), (0, 0.316, PI / 2), (0.0825, 0, PI / 2),
      (-0.0825, 0.384, -PI / 2), (0, 0, PI / 2), (0.088, 0, PI / 2)]
FLANGE_D = 0.107
MASSES = [4.971, 0.647, 3.229, 3.588, 1.226, 1.667, 0.736]
# Our wrist: 35 mm sensor, the standard hand's TCP 0.1034 m further, rotated -pi/4.
FLANGE_TO_TCP_Z = 0.035 + 0.1034


def _rot_x(a):
    c, s = np.cos(a), np.sin(a)
    T = np.eye(4)
    T[1:3, 1:3] = [[c, -s], [s, c]]
    return T


def _rot_z(a):
    c, s = np.cos(a), np.sin(a)
    T = np.eye(4)
    T[:2, :2] = [[c, -s], [s, c]]
    return T


def _trans(x=0.0, z=0.0):
    T = np.eye(4)
    T[0, 3], T[2, 3] = x, z
    return T


def dh_flange(q):
    """Craig: T_{i-1,i} = RotX(alpha_{i-1}) TransX(a_{i-1}) RotZ(q_i) TransZ(d_i)."""
    T = np.eye(4)
    for (a, d, alpha), qi in zip(DH, q):
        T = T @ _rot_x(alpha) @ _trans(x=a) @ _rot_z(qi) @ _trans(z=d)
    return T @ _trans(z=FLANGE_D)


def dh_tcp(q):
    return dh_flange(q) @ _rot_z(-PI / 4) @ _trans(z=FLANGE_TO_TCP_Z)


@pytest.fixture(scope="module")
def panda():
    plant, info = load_serial_arm(franka_panda_config())
    return plant, info, plant.CreateDefaultContext()


def _postures(info, count=8, seed=5):
    rng = np.random.default_rng(seed)
    lo, hi = info.position_lower_rad, info.position_upper_rad
    return np.vstack([np.zeros(7), PANDA_READY_Q, lo + (hi - lo) * rng.random((count, 7))])


def test_the_table_check_at_zero():
    X = dh_flange(np.zeros(7))
    np.testing.assert_allclose(X[:3, 3], [0.088, 0.0, 0.926], atol=1e-15)
    np.testing.assert_allclose(X[:3, 2], [0.0, 0.0, -1.0], atol=1e-15)


def test_flange_and_tcp_pose_equal_the_dh_product(panda):
    plant, info, context = panda
    for q in _postures(info):
        plant.SetPositions(context, q)
        X_flange = plant.CalcRelativeTransform(context, plant.world_frame(), info.flange_frame)
        X_tcp = plant.CalcRelativeTransform(context, plant.world_frame(), info.tcp_frame)
        np.testing.assert_allclose(X_flange.GetAsMatrix4(), dh_flange(q), atol=1e-9, rtol=0)
        np.testing.assert_allclose(X_tcp.GetAsMatrix4(), dh_tcp(q), atol=1e-9, rtol=0)


def _finite_difference_jacobian(q, h=1e-6):
    """[w; v] of the TCP in W by central differences of the DH product."""
    J = np.zeros((6, 7))
    for i in range(7):
        dq = np.zeros(7)
        dq[i] = h
        Xp, Xm = dh_tcp(q + dq), dh_tcp(q - dq)
        R = dh_tcp(q)[:3, :3]
        dR = (Xp[:3, :3] - Xm[:3, :3]) / (2 * h)
        W = dR @ R.T                                 # skew(omega)
        J[:3, i] = [W[2, 1], W[0, 2], W[1, 0]]
        J[3:, i] = (Xp[:3, 3] - Xm[:3, 3]) / (2 * h)
    return J


def test_tcp_jacobian_equals_finite_differences_of_the_dh_product(panda):
    plant, info, context = panda
    for q in _postures(info, count=5, seed=9):
        plant.SetPositions(context, q)
        J = plant.CalcJacobianSpatialVelocity(context, JacobianWrtVariable.kV, info.tcp_frame,
                                              [0, 0, 0], plant.world_frame(), plant.world_frame())
        np.testing.assert_allclose(J, _finite_difference_jacobian(q), atol=1e-8, rtol=0)


def test_masses_rotor_inertia_and_limits_from_the_model(panda):
    plant, info, context = panda
    for k, m in enumerate(MASSES, start=1):
        assert plant.GetBodyByName(f"panda_link{k}").default_mass() == m
    # Reflected rotor inertia (gear 100): 0.15 kg m^2 joints 1-4, 0.04 kg m^2 joints 5-7 (assumed).
    from pydrake.multibody.tree import JointActuatorIndex
    reflected = [plant.get_joint_actuator(JointActuatorIndex(a)).default_reflected_inertia()
                 for a in range(plant.num_actuators())]
    np.testing.assert_allclose(reflected, [0.15] * 4 + [0.04] * 3, rtol=1e-12)
    # Mass matrix positive definite everywhere we look.
    for q in _postures(info, count=4):
        plant.SetPositions(context, q)
        assert np.linalg.eigvalsh(plant.CalcMassMatrix(context)).min() > 0.03


def test_home_points_the_tool_down_and_has_a_tool_tip(panda):
    plant, info, context = panda
    plant.SetPositions(context, PANDA_HOME_Q)
    X = plant.CalcRelativeTransform(context, plant.world_frame(), info.tcp_frame)
    np.testing.assert_allclose(X.rotation().matrix(), np.diag([1.0, -1.0, -1.0]), atol=1e-12)
    np.testing.assert_allclose(X.translation(), [0.4635, 0.0, 0.3678], atol=1e-4)
    # The tool tip sphere: lowest point at the TCP when the tool points down.
    from pydrake.geometry import SceneGraph
    from pydrake.multibody.parsing import Parser
    from pydrake.multibody.plant import AddMultibodyPlantSceneGraph
    from pydrake.systems.framework import DiagramBuilder
    builder = DiagramBuilder()
    p2, sg = AddMultibodyPlantSceneGraph(builder, 0.0)
    Parser(p2).AddModels(str(info.model_file))
    p2.Finalize()
    inspector = sg.model_inspector()
    ids = p2.GetCollisionGeometriesForBody(p2.GetBodyByName(info.tool_body_name))
    names = {inspector.GetName(g).split("::")[-1]: g for g in ids}
    assert "tool_tip" in names
    g = names["tool_tip"]
    X_BG = inspector.GetPoseInFrame(g)
    radius = inspector.GetShape(g).radius()
    tcp_in_body = p2.GetFrameByName("tcp").GetFixedPoseInBodyFrame().translation()
    np.testing.assert_allclose(X_BG.translation() + [0, 0, radius], tcp_in_body, atol=1e-12)
