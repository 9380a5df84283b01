"""analyze / analysis_report: the dict behind the CLI's --json."""

import json

import numpy as np

from hybrid_systems.analysis.bounds import yumi_mass_matrix
from hybrid_systems.analysis.instability import yumi_instability_cases
from hybrid_systems.analysis.kinematics import tcp_jacobian
from hybrid_systems.analysis.report import analysis_report, analyze
from hybrid_systems.arm import YUMI_HOME_Q


def test_analyze_home_and_instability_case():
    J = tcp_jacobian(YUMI_HOME_Q)
    out = analyze(J=J, force_directions=["z"], task_directions=["rx", "ry", "rz", "x", "y", "z"],
                  position_gain_per_s=[1 / 0.12] * 7, time_constants_s=[0.03] * 7,
                  variant="modified", damping=[4, 4, 4, 40, 40, 40],
                  mass_matrix=yumi_mass_matrix(YUMI_HOME_Q), period_s=0.04)
    json.dumps(out)
    for key in ("variant", "eigenvalues", "max_real_part", "alpha_1_range", "alpha_2"):
        assert key in out
    assert out["stable"] and out["max_real_part"] == max(re for re, _ in out["eigenvalues"])
    assert len(out["alpha_1_range"]) == 2 and out["alpha_2"] > 0
    assert out["lyapunov_check"]["derivative_negative_semidefinite"]
    case = yumi_instability_cases()[0]
    bad = analyze(J=case.jacobian(), force_directions=case.force_directions,
                  task_directions=case.task_directions,
                  position_gain_per_s=case.position_gain_per_s,
                  time_constants_s=case.time_constants_s, variant="classical")
    assert not bad["stable"] and bad["max_real_part_by_variant"]["modified"] < 0
    # The classical loop fails the Lyapunov check of (17) as well (second method).
    assert not bad["lyapunov_check"]["derivative_negative_semidefinite"]
    text = analysis_report(bad)
    assert "UNSTABLE" in text and "alpha_1 range" in text
    assert np.isclose(bad["max_real_part"], case.max_real_part("classical"))
