"""Proof that the environments are open (issue 18, item 2): a kind from outside the package.

The first half of this file is the whole new kind, as an integrator would
write it (docs/architecture.md, "Adding a part kind"): a plane the TCP
presses into, pushing back with a linear spring-damper along its normal,
f = max(0, k d + c d') n with d the penetration. Registering it puts its YAML
tag ``!SpringDamperPlane`` into the schema; the tests then load it from YAML,
validate it (dotted paths), design D for it, run it (health checks included)
and read the run's physics back against the law.
"""

import dataclasses
from dataclasses import dataclass, field

import numpy as np
import pytest

from pydrake.common.value import AbstractValue
from pydrake.multibody.math import SpatialForce
from pydrake.multibody.plant import ExternallyAppliedSpatialForce
from pydrake.systems.framework import LeafSystem

from hybrid_systems.environments.fmu import TcpPointKinematics
from hybrid_systems.parts import (DiagramPart, EnvironmentGeometry, EnvironmentKind, register,
                                  unregister)


@dataclass
class SpringDamperPlane:
    """A fixed plane pushing back on the TCP with a linear spring-damper."""

    # Outward unit normal of the plane, W.
    normal: list[float] = field(default_factory=lambda: [0.0, 0.0, 1.0])
    # Distance of the plane from the initial TCP, along -normal, m (> 0).
    gap_m: float = 0.005
    # Stiffness k, N/m (> 0).
    stiffness_N_per_m: float = 2000.0
    # Damping c, N s/m (>= 0).
    damping_N_s_per_m: float = 20.0


class SpringDamperPlaneSystem(LeafSystem):
    """The plane's force on the tool at the TCP.

    .. pydrake_system::

        name: SpringDamperPlaneSystem
        input_ports:
        - plant_state
        output_ports:
        - applied_spatial_force
        - F_contact_W

    d = (p_s - p_WT) . n, f_W = max(0, k d + c d') n on the tool when d > 0
    (0 otherwise); ``F_contact_W = -f_W`` is the tool's force on the plane.
    Precondition: a finalized plant with the frame ``tcp_frame``.
    """

    def __init__(self, plant, config, X_WT0, tcp_frame):
        super().__init__()
        frame = plant.GetFrameByName(tcp_frame)
        self._kinematics = TcpPointKinematics(plant, frame)
        self._body = frame.body().index()
        self._p_BT = frame.GetFixedPoseInBodyFrame().translation()
        self.normal_W = np.asarray(config.normal, float) / np.linalg.norm(config.normal)
        self.surface_W = X_WT0.translation() - config.gap_m * self.normal_W
        self._k, self._c = config.stiffness_N_per_m, config.damping_N_s_per_m
        self.DeclareVectorInputPort("plant_state", plant.num_multibody_states())
        self.DeclareAbstractOutputPort(
            "applied_spatial_force", lambda: AbstractValue.Make([ExternallyAppliedSpatialForce()]),
            self._applied)
        self.DeclareVectorOutputPort("F_contact_W", 3, self._contact)

    def force_on_tool_W(self, context):
        p, v = self._kinematics.position_velocity(self.get_input_port().Eval(context))
        depth = (self.surface_W - p) @ self.normal_W
        push = self._k * depth - self._c * (v @ self.normal_W) if depth > 0.0 else 0.0
        return max(push, 0.0) * self.normal_W

    def _applied(self, context, output):
        force = ExternallyAppliedSpatialForce()
        force.body_index, force.p_BoBq_B = self._body, self._p_BT
        force.F_Bq_W = SpatialForce(np.zeros(3), self.force_on_tool_W(context))
        output.set_value([force])

    def _contact(self, context, output):
        output.SetFromVector(-self.force_on_tool_W(context))


class SpringDamperPlaneKind(EnvironmentKind):
    config = SpringDamperPlane
    passive_by_construction = False      # an explicit force law can inject energy

    def validate(self, env, scenario, c, scenario_dir):
        c.unit_vector("normal", env.normal)
        c.number("gap_m", env.gap_m, low=0.0, low_open=True)
        c.number("stiffness_N_per_m", env.stiffness_N_per_m, low=0.0, low_open=True)
        c.number("damping_N_s_per_m", env.damping_N_s_per_m, low=0.0)

    def stiffness_problem(self, env, scenario_dir):
        return None

    def stiffness_estimate(self, env, fmu_path=None):
        return env.stiffness_N_per_m, "environment.stiffness_N_per_m"

    def contact_normal_W(self, env):
        return np.asarray(env.normal, float) / np.linalg.norm(env.normal)

    def add_to_diagram(self, env, *, builder, plant, X_WT0, resolved):
        system = builder.AddNamedSystem("spring_damper_plane", SpringDamperPlaneSystem(
            plant, env, X_WT0, resolved.scenario.controller.tcp_frame))
        builder.Connect(plant.get_state_output_port(), system.get_input_port())
        builder.Connect(system.GetOutputPort("applied_spatial_force"),
                        plant.GetInputPort("applied_spatial_force"))
        return DiagramPart(system=system, contact_port=system.GetOutputPort("F_contact_W"))

    def health_geometry(self, env, station, *, scenario_dir=None, default_travel_m=0.03):
        system = station.systems["environment"]
        return EnvironmentGeometry(
            into_W=-system.normal_W, surface_W=system.surface_W,
            contact_stiffness_N_per_m=env.stiffness_N_per_m,
            contact_damping_N_s_per_m=env.damping_N_s_per_m, travel_m=default_travel_m)


# --------------------------------------------------------------------------
# The tests

from hybrid_systems import config as cfg  # noqa: E402
from hybrid_systems.errors import ScenarioError  # noqa: E402
from hybrid_systems.resolve import resolve_scenario  # noqa: E402
from hybrid_systems.runner import run_scenario  # noqa: E402
from hybrid_systems.scenario import load_scenario  # noqa: E402
from hybrid_systems.scenario_analysis import design_scenario  # noqa: E402

SCENARIO = """\
plane:
  duration_s: 2.0
  controller: !ModifiedHybridController
    period_s: 0.04
    damping_N_s_per_m: [40.0, 40.0, 40.0]
  contact_switch:
    directions: [z]
    threshold_N: 0.3
    desired_force: [-5.0]
  reference:
    direction: [0.0, 0.0, -1.0]
    speed_m_per_s: 0.03
    distance_m: 0.008
  environment: !SpringDamperPlane
    {environment}
  gain_design:
    damping_ratio: [1.0]
"""


@pytest.fixture
def plane_kind():
    kind = register(SpringDamperPlaneKind())
    yield kind
    unregister(kind)


def _write(tmp_path, environment="stiffness_N_per_m: 2000.0", name="plane.yaml"):
    path = tmp_path / name
    path.write_text(SCENARIO.format(environment=environment))
    return path


def test_the_tag_loads_the_kind(plane_kind, tmp_path):
    scenario, _, _ = load_scenario(_write(tmp_path))
    assert type(scenario.environment) is SpringDamperPlane
    assert scenario.environment.stiffness_N_per_m == 2000.0
    assert scenario.environment.damping_N_s_per_m == 20.0     # the dataclass default


def test_validation_names_the_kinds_fields_by_dotted_path(plane_kind, tmp_path):
    path = _write(tmp_path, "{stiffness_N_per_m: -1.0, normal: [0.0, 0.0, 0.0], gap_m: 0.0}")
    with pytest.raises(ScenarioError) as info:
        load_scenario(path)
    paths = {p.path for p in info.value.problems}
    assert {"environment.stiffness_N_per_m", "environment.normal",
            "environment.gap_m"} <= paths
    # The raw pre-check knows the kind's fields too (before Drake's loader).
    with pytest.raises(ScenarioError) as info:
        load_scenario(_write(tmp_path, "stifness_N_per_m: 10.0", "typo.yaml"))
    (problem,) = info.value.problems
    assert problem.path == "environment.stifness_N_per_m"
    assert "did you mean 'stiffness_N_per_m'" in problem.message
    # A pulling f_d is refused through the kind's contact normal.
    text = _write(tmp_path).read_text().replace("[-5.0]", "[5.0]")
    (tmp_path / "pull.yaml").write_text(text)
    with pytest.raises(ScenarioError) as info:
        load_scenario(tmp_path / "pull.yaml")
    assert [p.path for p in info.value.problems] == ["contact_switch.desired_force[0]"]
    assert "pulls the tool away from the SpringDamperPlane" in info.value.problems[0].message


def test_the_design_uses_the_kinds_stiffness(plane_kind, tmp_path):
    """The designed D for the plane equals the design for a wall of the same stiffness
    (the design sees the environment only through its stiffness estimate)."""
    scenario, _, folder = load_scenario(_write(tmp_path))
    resolved = resolve_scenario(scenario, folder)
    assert resolved.stiffness_estimate_N_per_m == [2000.0]
    assert resolved.stiffness_source == "environment.stiffness_N_per_m"
    wall = resolve_scenario(scenario.__class__(**{
        **scenario.__dict__, "environment": cfg.Wall(contact_stiffness_N_per_m=2000.0)}), folder)
    assert resolved.design.D_N_s_per_m == pytest.approx(wall.design.D_N_s_per_m, rel=1e-12)
    report = design_scenario(scenario, name="plane", out_dir=tmp_path / "design",
                             scenario_dir=folder)
    assert report["json"]["D_N_s_per_m"] == pytest.approx(list(resolved.design.D_N_s_per_m))
    assert "!SpringDamperPlane" in (tmp_path / "design" / "scenario_resolved.yaml").read_text()


def test_a_run_with_the_kind_is_healthy_and_obeys_its_law(plane_kind, tmp_path):
    scenario, _, folder = load_scenario(_write(tmp_path))
    result = run_scenario(scenario, name="plane", out_dir=tmp_path / "run", scenario_dir=folder,
                          plot=False, progress=False)
    assert result.ok, result.metrics.get("reason")
    health = result.metrics["health"]
    for name in ("finite_signals", "penetration", "contact_force_limit",
                 "environment_passivity"):
        assert health[name]["passed"], (name, health[name])
    # The force loop pushes with f_d = -5 N (the tool pushes down on the plane;
    # it is still creeping on the loop's slow coupled pole, docs/full_loop_design.md) ...
    signals = result.signals
    assert result.metrics["force_settling_time_s"] is not None
    assert signals["contact_force_z_N"].iloc[-1] == pytest.approx(-5.0, abs=0.4)
    # ... exactly as on Drake's own compliant wall of the same linear k and c: the
    # explicit Python law and SAP's implicit contact, the same physics.
    wall = dataclasses.replace(scenario, environment=cfg.Wall(
        contact_stiffness_N_per_m=2000.0, contact_damping_N_s_per_m=20.0,
        friction_coefficient=0.0))
    on_wall = run_scenario(wall, name="wall", out_dir=tmp_path / "wall", scenario_dir=folder,
                           plot=False, progress=False).signals
    assert len(on_wall) == len(signals)
    assert np.max(np.abs(on_wall["contact_force_z_N"] - signals["contact_force_z_N"])) < 0.05
    # ... and the plane's force at the end is k d of the TCP's depth, read from the
    # station's own plant at the logged posture (a second way to the same number).
    station = result.station
    plant, system = station.plant, station.systems["environment"]
    context = plant.CreateDefaultContext()
    last = signals.iloc[-1]
    q = [last[f"q_{i}"] for i in range(station.resolved.num_joints)]
    plant.SetPositions(context, station.robot_instance, np.asarray(q))
    tcp = plant.GetFrameByName(station.scenario.controller.tcp_frame, station.robot_instance)
    depth = (system.surface_W - tcp.CalcPoseInWorld(context).translation()) @ system.normal_W
    assert -last["contact_force_z_N"] == pytest.approx(2000.0 * depth, rel=0.02)
    # The resolved scenario is dumped with the kind's tag and loads again.
    again, _, _ = load_scenario(tmp_path / "run" / "scenario_resolved.yaml")
    assert again.environment == scenario.environment


def test_without_registration_the_tag_is_unknown(tmp_path):
    """Registered for each test above, unregistered after it: the schema is as shipped."""
    with pytest.raises(ScenarioError) as info:
        load_scenario(_write(tmp_path))
    assert "unknown tag !SpringDamperPlane" in info.value.problems[0].message
    assert "SpringDamperPlane" not in repr(cfg.Scenario.__annotations__["environment"])
