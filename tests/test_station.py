"""The station builder for integrators: callbacks, exported ports, open loop."""

from pathlib import Path

import numpy as np
import pytest

from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource

from hybrid_systems import config as cfg
from hybrid_systems.config import Scenario
from hybrid_systems.scenario import load_scenario
from hybrid_systems.station import MakeHybridStation, exported_port_names

SCENARIOS = Path(__file__).resolve().parents[1] / "scenarios"


def test_callbacks_run_in_order_and_ports_are_named_model_dot_port():
    calls = []
    scenario, _, folder = load_scenario(SCENARIOS / "fig5_designed.yaml")

    def preload(parser):
        # Before the robot: the plant holds no arm yet.
        assert not parser.plant().HasModelInstanceNamed("yumi_right_arm")
        calls.append("preload")

    def prefinalize(parser):
        assert not parser.plant().is_finalized()
        assert parser.plant().HasModelInstanceNamed("yumi_right_arm")
        calls.append("prefinalize")

    def prebuild(builder):
        controller = builder.GetSubsystemByName("controller")
        assert controller.GetOutputPort("velocity_command").size() == 7
        calls.append("prebuild")

    station = MakeHybridStation(scenario, scenario_dir=folder,
                                parser_preload_callback=preload,
                                parser_prefinalize_callback=prefinalize,
                                prebuild_callback=prebuild)
    assert calls == ["preload", "prefinalize", "prebuild"]
    inputs, outputs = exported_port_names(station.diagram)
    assert inputs == []
    for name in ["robot.state", "sensor.F_TCP_W_measured", "controller.velocity_command",
                 "contact_switch.mode", "contact_switch.selection", "reference.X_WT_desired",
                 "environment.F_contact_W", "plant.contact_results"]:
        assert name in outputs, name
    assert all("." in name for name in outputs)


def test_the_callers_scenario_is_not_modified():
    scenario, _, folder = load_scenario(SCENARIOS / "fig5_designed.yaml")
    before = list(scenario.controller.damping_N_s_per_m)
    station = MakeHybridStation(scenario, scenario_dir=folder)
    assert scenario.controller.damping_N_s_per_m == before
    assert station.scenario.controller.damping_N_s_per_m[2] != before[2]


def test_open_loop_station_takes_an_integrators_command():
    scenario = Scenario(environment=cfg.NoEnvironment())
    station = MakeHybridStation(scenario, include_controller=False, add_loggers=False)
    inputs, outputs = exported_port_names(station.diagram)
    assert inputs == ["robot.velocity_command"]
    builder = DiagramBuilder()
    inner = builder.AddSystem(station.diagram)
    command = np.array([0.1, 0, 0, 0, 0, 0, 0])
    source = builder.AddSystem(ConstantVectorSource(command))
    builder.Connect(source.get_output_port(), inner.GetInputPort("robot.velocity_command"))
    diagram = builder.Build()
    simulator = Simulator(diagram)
    simulator.AdvanceTo(0.3)
    x = inner.GetOutputPort("robot.state").Eval(inner.GetMyContextFromRoot(
        simulator.get_context()))
    # The ideal lag: 0.1 (1 - exp(-0.3 / 0.03)) on joint 1, nothing elsewhere.
    assert x[7] == pytest.approx(0.1 * (1 - np.exp(-10.0)), rel=1e-3)
    assert np.abs(x[8:]).max() < 1e-6


def test_a_scenario_built_in_code_is_validated():
    from hybrid_systems.errors import ScenarioError
    bad = Scenario(controller=cfg.ModifiedHybridController(damping_N_s_per_m=[40.0, 40.0, 0.0]))
    with pytest.raises(ScenarioError, match=r"controller.damping_N_s_per_m\[2\]: must be > 0"):
        MakeHybridStation(bad)


def test_frictionless_plate_ground_truth_equals_the_contact_results():
    """The C++ ground truth (plate joint's generalized contact force along the
    guide) equals the Python ContactForceMonitor that sums the contact results."""
    from hybrid_systems.environments.native import ContactForceMonitor
    scenario, _, folder = load_scenario(SCENARIOS / "fig5_designed.yaml")
    station = MakeHybridStation(scenario, scenario_dir=folder)
    monitor = station.systems["contact_monitor"]
    assert not isinstance(monitor, ContactForceMonitor)
    simulator = Simulator(station.diagram)
    reference = ContactForceMonitor(plant=station.plant)
    checked = 0
    for t in (0.35, 0.6, 1.0):
        simulator.AdvanceTo(t)
        root = simulator.get_context()
        plant_context = station.plant.GetMyContextFromRoot(root)
        ref_context = reference.CreateDefaultContext()
        reference.GetInputPort("contact_results").FixValue(
            ref_context, station.plant.get_contact_results_output_port().Eval(plant_context))
        expected = reference.GetOutputPort("F_contact_W").Eval(ref_context)
        actual = monitor.GetOutputPort("F_contact_W").Eval(monitor.GetMyContextFromRoot(root))
        np.testing.assert_allclose(actual, expected, atol=1e-9)
        checked += expected[2] < -0.1
    assert checked == 3


def test_logged_measured_force_is_what_the_controller_sampled():
    """Default log: the sensor reading at each controller sample, held (C++
    zero-order hold). Against the every-sample log of the same run, the held
    value after sample t_k is the reading taken at t_k (the controller's update
    at t_k sees the state the log shows at t_k + h, one plant step later), and
    the run itself does not change."""
    from hybrid_systems.analysis.simulated import simulate_scenario
    runs = {}
    for mode in cfg.MEASURED_FORCE_LOGGING:
        scenario, _, folder = load_scenario(
            SCENARIOS / "fig5_designed.yaml", scenario_text=(
                f"{{duration_s: 0.6, logging: {{period_s: 0.001, measured_force: {mode}}}}}"))
        station, signals = simulate_scenario(scenario, scenario_dir=folder)
        runs[mode] = signals
        assert ("measured_force_hold" in {s.get_name() for s in station.diagram.GetSystems()}) \
            == (mode == "controller_samples")
    held, every = runs["controller_samples"], runs["every_sample"]
    np.testing.assert_array_equal(held.q_3.to_numpy(), every.q_3.to_numpy())
    t = held.time_s.to_numpy()
    columns = [f"force_{a}_N" for a in "xyz"] + [f"torque_{a}_N_m" for a in "xyz"]
    ts, h = 0.04, 0.001
    checked = 0
    for k in range(1, 15):
        t_k = k * ts
        window = (t > t_k + 1e-9) & (t <= t_k + ts + 1e-9)
        sampled = every[np.isclose(t, t_k + h)][columns].to_numpy()[0]
        np.testing.assert_array_equal(held[window][columns].to_numpy(),
                                      np.tile(sampled, (window.sum(), 1)))
        checked += abs(sampled[2]) > 0.3
    assert checked >= 5  # the check covers the contact phase
    with pytest.raises(Exception, match="measured_force"):
        load_scenario(SCENARIOS / "fig5_designed.yaml",
                      scenario_text="{logging: {measured_force: sometimes}}")


def test_a_failing_simulation_becomes_a_simulation_error_with_its_time():
    from pydrake.systems.framework import LeafSystem

    from hybrid_systems.analysis.simulated import initialize_and_advance
    from hybrid_systems.errors import SimulationError

    class FailsAtTenMilliseconds(LeafSystem):
        def __init__(self):
            super().__init__()
            self.DeclareDiscreteState(1)
            self.DeclarePeriodicDiscreteUpdateEvent(0.001, 0.0, self._update)

        def _update(self, context, discrete_state):
            if context.get_time() >= 0.01 - 1e-12:
                raise RuntimeError("the model left its valid range")

    builder = DiagramBuilder()
    builder.AddSystem(FailsAtTenMilliseconds())
    simulator = Simulator(builder.Build())
    with pytest.raises(SimulationError, match="probe run failed: .*valid range") as info:
        initialize_and_advance(simulator, 1.0, what="probe run")
    assert info.value.time_s == pytest.approx(0.01)
