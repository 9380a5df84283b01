"""The analysis's own kinematics against Drake's on the parsed URDF, and the planar arm."""

import numpy as np
import pytest

from hybrid_systems.analysis.kinematics import (
    planar_forward,
    planar_jacobian,
    select_rows,
    tcp_jacobian,
    tcp_pose,
)
from hybrid_systems.arm import YUMI_HOME_Q, YUMI_RIGHT_ARM_TABLE
from hybrid_systems.errors import ConfigError, DimensionError


@pytest.fixture(scope="module")
def drake_arm():
    from rigs import finalized_yumi_plant

    plant, _ = finalized_yumi_plant(0.0)
    return plant, plant.CreateDefaultContext()


def test_tcp_jacobian_matches_drake_at_random_postures(drake_arm):
    from pydrake.multibody.tree import JacobianWrtVariable

    plant, context = drake_arm
    lo = np.array([r.lower_rad for r in YUMI_RIGHT_ARM_TABLE])
    hi = np.array([r.upper_rad for r in YUMI_RIGHT_ARM_TABLE])
    q = np.random.default_rng(3).uniform(lo, hi, (25, 7))
    J = tcp_jacobian(q)                       # one vectorized call for the whole stack
    X = tcp_pose(q)
    tcp, world = plant.GetFrameByName("tcp"), plant.world_frame()
    for qi, Ji, Xi in zip(q, J, X):
        plant.SetPositions(context, qi)
        J_drake = plant.CalcJacobianSpatialVelocity(context, JacobianWrtVariable.kV, tcp,
                                                    np.zeros(3), world, world)
        X_drake = plant.CalcRelativeTransform(context, world, tcp)
        np.testing.assert_allclose(Ji, J_drake, atol=1e-9, rtol=0)
        np.testing.assert_allclose(Xi[:3, :3], X_drake.rotation().matrix(), atol=1e-9)
        np.testing.assert_allclose(Xi[:3, 3], X_drake.translation(), atol=1e-9)


def test_home_posture_tool_points_down():
    X = tcp_pose(YUMI_HOME_Q)
    np.testing.assert_allclose(X[:3, 3], [0.38, -0.20, 0.18], atol=2e-3)
    assert X[2, 2] == pytest.approx(-1.0, abs=1e-3)


def test_translational_rows_are_the_derivative_of_the_tcp_position():
    q = np.array([0.2, -0.7, 0.4, 0.5, -1.2, 0.8, 0.3])
    h = 1e-6
    fd = np.stack([(tcp_pose(q + h * e)[:3, 3] - tcp_pose(q - h * e)[:3, 3]) / (2 * h)
                   for e in np.eye(7)], axis=1)
    np.testing.assert_allclose(tcp_jacobian(q)[3:], fd, atol=1e-8)


def test_planar_jacobian_hand_case_and_finite_differences():
    L = [0.4, 0.3, 0.2]
    J = planar_jacobian(np.zeros(3), L)       # stretched along x: dx = 0, dy = suffix sums
    np.testing.assert_allclose(J, [[0, 0, 0], [0.9, 0.5, 0.2]], atol=1e-15)
    q = np.random.default_rng(0).uniform(-3, 3, (5, 3))
    h = 1e-6
    for qi, Ji in zip(q, planar_jacobian(q, L)):
        fd = np.stack([(planar_forward(qi + h * e, L) - planar_forward(qi - h * e, L)) / (2 * h)
                       for e in np.eye(3)], axis=1)
        np.testing.assert_allclose(Ji, fd, atol=1e-8)
    # With the orientation row: the end link's angle q1 + q2 + q3 moves by 1
    # per joint (row of ones) and comes first, as rz in Drake's order.
    J_full = planar_jacobian(q, L, with_orientation=True)
    np.testing.assert_array_equal(J_full[:, 0, :], np.ones((5, 3)))
    np.testing.assert_array_equal(J_full[:, 1:, :], planar_jacobian(q, L))


def test_bad_shapes_and_names_raise_typed_errors():
    with pytest.raises(DimensionError, match=r"\(\.\.\., 7\)"):
        tcp_jacobian(np.zeros(6))
    with pytest.raises(DimensionError, match="lengths"):
        planar_jacobian(np.zeros(2), [0.3, -0.1])
    with pytest.raises(ConfigError, match="task_directions"):
        select_rows(np.zeros((6, 7)), ["z", "w"])


def test_select_rows_keeps_the_named_order_so_rows_match_the_selection():
    """Rows come in the order named (the controller's), like selection_vector's entries."""
    from hybrid_systems.analysis.linearization import joint_space_selection, selection_vector

    J6 = tcp_jacobian(YUMI_HOME_Q)
    np.testing.assert_array_equal(select_rows(J6, ["z", "x"]), J6[[5, 3]])
    # The same task in two orders with z force-controlled: the same joint-space
    # selection G = (S_perp J)^+ (S_perp J) (the projector onto the x, y rows).
    G = {}
    for task in (["x", "y", "z"], ["z", "x", "y"]):
        G[task[0]] = joint_space_selection(select_rows(J6, task), selection_vector(["z"], task),
                                           "modified")
    np.testing.assert_allclose(G["z"], G["x"], atol=1e-12)
    # Not vacuous: force-controlling x instead gives another projector.
    other = joint_space_selection(select_rows(J6, ["x", "y", "z"]),
                                  selection_vector(["x"], ["x", "y", "z"]), "modified")
    assert np.max(np.abs(other - G["x"])) > 0.1
