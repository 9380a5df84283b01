"""What the Fig. 5 station's speed rests on, checked without timing (issue 23).

Every subsystem of a Diagram costs the Simulator something at every 1 ms plant
step, whether it computes anything or not (its context's time, its event
collections, its next update time, its dependency trackers: docs/benchmarks.md,
"Results of issue 23, part 5"). So:

- the reference is one TrajectorySource and one Demultiplexer (2 systems, 6
  before), with exactly the values of the general form (constant sources and
  multiplexers), which it keeps for a quaternion with a -0.0 in it;
- the contact switch computes a desired wrench that is +0.0 in every
  direction once, not at every sample;
- the Fig. 5 station holds no more subsystems than these counts add up to.
"""

from pathlib import Path

import numpy as np
import pytest

from pydrake.math import RigidTransform, RotationMatrix
from pydrake.systems.framework import Diagram, DiagramBuilder

from hybrid_systems.config import CartesianApproach, ContactSwitchConfig
from hybrid_systems.control.switch_reference import (CartesianApproachReference, ContactSwitch,
                                                     pose_vector_from_transform)
from hybrid_systems.scenario import load_scenario
from hybrid_systems.station import MakeHybridStation

ROOT = Path(__file__).resolve().parents[1]


class _GeneralFormReference(CartesianApproachReference):
    """
    .. pydrake_system::

        name: _GeneralFormReference
        input_ports: []
        output_ports:
        - X_WT_desired
        - V_WT_desired

    The reference built the general way (the form before issue 23, part 5):
    the position's trajectory, the orientation and the zero angular velocity
    from constant sources, joined by multiplexers.
    """

    def _build(self):
        breaks, samples = self._path_samples()
        builder = DiagramBuilder()
        self._build_with_constant_orientation(builder, breaks, samples)
        builder.BuildInto(self)


def _random_rotation(rng):
    Q = np.linalg.qr(rng.normal(size=(3, 3)))[0]
    return RotationMatrix(Q if np.linalg.det(Q) > 0 else -Q)


def _configs(rng, count):
    for k in range(count):
        yield CartesianApproach(
            direction=list(rng.normal(size=3)),
            speed_m_per_s=[0.03, 0.0, float(rng.uniform(0.001, 0.1))][k % 3],
            distance_m=[0.008, float(rng.uniform(0.001, 0.05)), 0.0][k % 3 if k % 4 else 0],
            start_delay_s=[0.0, 0.3][k % 2], start_offset_m=list(rng.normal(size=3) * 0.01))


def _assert_same_outputs(a, b, times):
    context_a, context_b = a.CreateDefaultContext(), b.CreateDefaultContext()
    for t in times:
        context_a.SetTime(t)
        context_b.SetTime(t)
        for port in ("X_WT_desired", "V_WT_desired"):
            x = a.GetOutputPort(port).Eval(context_a)
            y = b.GetOutputPort(port).Eval(context_b)
            assert x.tobytes() == y.tobytes(), (port, t, x, y)  # bit for bit, signs of 0 too


def test_single_source_reference_equals_the_general_form_bit_for_bit():
    rng = np.random.default_rng(23)
    rotations = [RotationMatrix(), RotationMatrix.MakeXRotation(np.pi)]
    for k, config in enumerate(_configs(rng, 24)):
        R = rotations[k] if k < len(rotations) else _random_rotation(rng)
        X_WT0 = RigidTransform(R, rng.normal(size=3))
        single = CartesianApproachReference(config, X_WT0)
        general = _GeneralFormReference(config, X_WT0)
        assert len(single.GetSystems()) == 2 and len(general.GetSystems()) == 6
        breaks = single._path_samples()[0]
        times = (list(np.linspace(0.0, 3.0, 301)) + breaks + [b + 1e-12 for b in breaks]
                 + [b - 1e-12 for b in breaks if b > 0] + [1e6])
        _assert_same_outputs(single, general, times)


def test_a_negative_zero_in_the_quaternion_keeps_the_general_form():
    # An identity rotation written with one -0.0 gives a quaternion with a -0.0,
    # which a polynomial would turn into +0.0.
    R = RotationMatrix(np.array([[1.0, 0.0, 0.0], [-0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]))
    X_WT0 = RigidTransform(R, [0.3, -0.2, 0.2])
    quaternion = pose_vector_from_transform(X_WT0)[:4]
    assert np.any((quaternion == 0.0) & np.signbit(quaternion))
    config = CartesianApproach(direction=[0.0, 0.0, -1.0], speed_m_per_s=0.03, distance_m=0.008)
    reference = CartesianApproachReference(config, X_WT0)
    assert len(reference.GetSystems()) == 6
    context = reference.CreateDefaultContext()
    context.SetTime(0.1)
    X = reference.GetOutputPort("X_WT_desired").Eval(context)
    assert X[:4].tobytes() == quaternion.tobytes()
    _assert_same_outputs(reference, _GeneralFormReference(config, X_WT0), [0.0, 0.1, 1.0])


class _CountingSwitch(ContactSwitch):
    """
    .. pydrake_system::

        name: _CountingSwitch
        input_ports:
        - F_TCP_W_measured
        output_ports:
        - selection
        - F_TCP_W_desired
        - mode
        - latched_mode
        - latched_selection
        - switch_time

    A ContactSwitch that counts the calls of its desired-wrench calc.
    """

    def __init__(self, config, *, period_s):
        self.desired_calls = 0
        ContactSwitch.__init__(self, config, period_s=period_s)

    def _calc_desired(self, context, output):
        self.desired_calls += 1
        ContactSwitch._calc_desired(self, context, output)


@pytest.mark.parametrize("desired, calls_per_sample", [(0.0, 0), (-2.0, 1), (-0.0, 1)])
def test_a_zero_desired_wrench_is_computed_once(desired, calls_per_sample):
    switch = _CountingSwitch(ContactSwitchConfig(directions=["z"], threshold_N=0.3,
                                                 desired_force=[desired]), period_s=0.04)
    context = switch.CreateDefaultContext()
    port = switch.GetOutputPort("F_TCP_W_desired")
    samples = 6
    for k in range(samples):
        context.SetTime(0.04 * k)
        force = np.zeros(6)
        force[5] = -0.5 * k  # the switch goes to force control at k = 1
        switch.get_input_port().FixValue(context, force)
        mode = switch.GetOutputPort("selection").Eval(context)[5]
        value = port.Eval(context)
        expected = np.zeros(6)
        expected[5] = desired if mode > 0.5 else 0.0
        assert value.tobytes() == expected.tobytes()
    assert switch.desired_calls == 1 + calls_per_sample * (samples - 1)


def _leaf_and_diagram_count(system):
    count = 1
    if isinstance(system, Diagram):
        count += sum(_leaf_and_diagram_count(child) for child in system.GetSystems())
    return count


def test_the_fig5_station_holds_only_the_systems_it_needs():
    scenario, _, folder = load_scenario(ROOT / "scenarios" / "fig5_designed.yaml")
    station = MakeHybridStation(scenario, scenario_dir=folder)
    floor = MakeHybridStation(scenario, scenario_dir=folder, include_controller=False,
                              add_loggers=False)
    reference = station.systems["reference"]
    assert len(reference.GetSystems()) == 2
    # Beyond the open-loop station: sensor, controller, switch (Python), the
    # reference (its Diagram and 2 parts), the contact monitor (a Diagram of
    # one gain), the measured force's hold, the log's multiplexer and sink.
    extra = _leaf_and_diagram_count(station.diagram) - _leaf_and_diagram_count(floor.diagram)
    assert extra == 3 + 3 + 2 + 3
