"""The hot path's fewer Python calls give the values of the systems they replace, bit for bit.

- AssemblyTaskSequencer: one Python output (AssemblyTaskLatch.task_outputs)
  split in C++; each exported port equals the latch's own port of that name.
- PegContactMonitor: one Python output split in C++; equals a
  ContactForceMonitor of the peg and a PegPenetrationMonitor fed the same
  contact results.
Checked along a real peg-in-hole run (approach, chamfer contact, insertion).
"""

from pathlib import Path

import numpy as np
import pytest

from pydrake.systems.analysis import ApplySimulatorConfig, Simulator

from hybrid_systems.control.assembly_task import TASK_OUTPUT_SIZES
from hybrid_systems.environments.native import ContactForceMonitor
from hybrid_systems.environments.peg_in_hole import PEG_BODY_NAME, PegPenetrationMonitor
from hybrid_systems.scenario import load_scenario
from hybrid_systems.station import MakeHybridStation

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def station():
    scenario, _, folder = load_scenario(ROOT / "scenarios" / "assembly_peg_in_hole.yaml",
                                        "assembly_admittance_offset_1mm")
    with MakeHybridStation(scenario, scenario_dir=folder) as built:
        yield built


def _samples(station, times):
    simulator = Simulator(station.diagram)
    ApplySimulatorConfig(station.scenario.simulator, simulator)
    simulator.Initialize()
    for t in times:
        simulator.AdvanceTo(t)
        yield simulator.get_context()


def test_sequencer_ports_equal_the_latch_ports_bit_for_bit(station):
    task = station.systems["task"]
    latch = task.latch
    phases = set()
    for root in _samples(station, (0.0, 0.3, 0.9, 1.5, 2.5)):
        task_context = task.GetMyContextFromRoot(root)
        latch_context = latch.GetMyContextFromRoot(root)
        for name in TASK_OUTPUT_SIZES:
            np.testing.assert_array_equal(task.GetOutputPort(name).Eval(task_context),
                                          latch.GetOutputPort(name).Eval(latch_context), name)
        phases.add(int(task.GetOutputPort("task_state").Eval(task_context)[0]))
        assert task.task_state(root) == latch.task_state(latch_context)
    assert len(phases) >= 2, f"the run should cross phases; saw {phases}"


def test_peg_contact_monitor_equals_the_two_monitors_it_replaces(station):
    plant = station.plant
    env = station.systems["environment"]
    monitor = station.systems["contact_monitor"]
    assert station.systems["penetration_monitor"] is monitor
    walls = {gid for name, gid in env.fixture_geometry_ids.items() if name.startswith("wall_")}
    force = ContactForceMonitor(plant=plant, tool_body_name=PEG_BODY_NAME)
    depth = PegPenetrationMonitor(peg_geometry_id=env.peg_geometry_id, wall_geometry_ids=walls)
    force_context, depth_context = force.CreateDefaultContext(), depth.CreateDefaultContext()
    touched = False
    for root in _samples(station, (0.3, 0.9, 1.2, 1.5, 2.5)):
        results = plant.get_contact_results_output_port().Eval(plant.GetMyContextFromRoot(root))
        touched |= results.num_point_pair_contacts() > 0
        force.get_input_port(0).FixValue(force_context, results)
        depth.get_input_port(0).FixValue(depth_context, results)
        context = monitor.GetMyContextFromRoot(root)
        np.testing.assert_array_equal(monitor.GetOutputPort("F_contact_W").Eval(context),
                                      force.get_output_port(0).Eval(force_context))
        np.testing.assert_array_equal(monitor.GetOutputPort("penetration_m").Eval(context),
                                      depth.get_output_port(0).Eval(depth_context))
    assert touched, "the samples should include contact"
