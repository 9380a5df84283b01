"""benchmarks/breakdown.py: the per-period cost breakdown counts every callback of
every Python system and splits nested time exclusively (a fake clock: no timing
is asserted)."""

import sys
from pathlib import Path

import pytest

BENCHMARKS = Path(__file__).resolve().parents[1] / "benchmarks"
sys.path.insert(0, str(BENCHMARKS))

from breakdown import timed_python_callbacks  # noqa: E402

from pydrake.systems.analysis import Simulator  # noqa: E402
from pydrake.common.value import AbstractValue  # noqa: E402
from pydrake.systems.framework import DiagramBuilder, LeafSystem, ValueProducer  # noqa: E402


class _FakeClock:
    """A clock that moves only when a callback says so."""

    def __init__(self):
        self.now = 0.0

    def __call__(self):
        return self.now


class _Source(LeafSystem):
    """
    .. pydrake_system::

        name: _Source
        input_ports: []
        output_ports:
        - y

    Its output costs 2 fake seconds per evaluation (depends on time: recomputed
    at every sample).
    """

    def __init__(self, clock):
        LeafSystem.__init__(self)
        self._clock = clock
        self.DeclareVectorOutputPort("y", 1, self._calc,
                                     prerequisites_of_calc={self.time_ticket()})

    def _calc(self, context, output):
        self._clock.now += 2.0
        output.SetAtIndex(0, context.get_time())


class _Sampler(LeafSystem):
    """
    .. pydrake_system::

        name: _Sampler
        input_ports:
        - u
        output_ports: []

    Every 4 ms: 3 fake seconds, the input (the source's 2), 1 more.
    """

    def __init__(self, clock):
        LeafSystem.__init__(self)
        self._clock = clock
        self._u = self.DeclareVectorInputPort("u", 1)
        self.DeclareDiscreteState(1)
        self.DeclarePeriodicDiscreteUpdateEvent(0.004, 0.0, self._update)

    def _update(self, context, discrete_state):
        self._clock.now += 3.0
        value = self._u.Eval(context)[0]
        self._clock.now += 1.0
        discrete_state.get_mutable_vector(0).SetAtIndex(0, value)


def _diagram(clock):
    builder = DiagramBuilder()
    source = builder.AddNamedSystem("source", _Source(clock))
    sampler = builder.AddNamedSystem("sampler", _Sampler(clock))
    builder.Connect(source.get_output_port(), sampler.get_input_port())
    return builder.Build()


def test_callbacks_are_counted_and_nested_time_is_exclusive():
    clock = _FakeClock()
    with timed_python_callbacks(clock, cpu_clock=clock) as times:
        diagram = _diagram(clock)
    simulator = Simulator(diagram)
    simulator.Initialize()
    simulator.AdvanceTo(0.1)
    rows = times.per_system()
    # Samples at 0, 4, ..., 96 ms: 25 (the one at 100 ms is the next step's).
    assert rows["sampler"]["calls"] == 25 and rows["source"]["calls"] == 25
    # The sampler's own 4 per call; the source's 2 are the source's alone.
    assert rows["sampler"]["seconds"] == pytest.approx(25 * 4.0)
    assert rows["source"]["seconds"] == pytest.approx(25 * 2.0)
    assert rows["sampler"]["class"] == "_Sampler"
    assert set(rows["sampler"]["callbacks"]) == {"PeriodicDiscreteUpdateEvent:_update"}
    # Everything the clock moved is attributed once.
    assert rows["sampler"]["seconds"] + rows["source"]["seconds"] == pytest.approx(clock.now)
    # The CPU clock is accounted the same way (here the same fake clock).
    for row in rows.values():
        assert row["cpu_seconds"] == pytest.approx(row["seconds"])


def test_the_patch_is_undone_and_systems_built_outside_are_not_timed():
    original = LeafSystem.DeclareVectorOutputPort
    original_producer = ValueProducer.__init__
    clock = _FakeClock()
    with timed_python_callbacks(clock) as times:
        assert LeafSystem.DeclareVectorOutputPort is not original
    assert LeafSystem.DeclareVectorOutputPort is original
    assert ValueProducer.__init__ is original_producer
    diagram = _diagram(clock)
    simulator = Simulator(diagram)
    simulator.AdvanceTo(0.01)
    assert times.per_system() == {}
    assert clock.now > 0  # the callbacks did run, untimed


def test_reset_clears_counts_but_keeps_the_timers():
    clock = _FakeClock()
    with timed_python_callbacks(clock) as times:
        diagram = _diagram(clock)
    simulator = Simulator(diagram)
    simulator.AdvanceTo(0.01)   # samples at 0, 4, 8 ms
    assert times.per_system()["sampler"]["calls"] == 3
    times.reset()
    assert times.per_system()["sampler"]["calls"] == 0
    simulator.AdvanceTo(0.02)   # 12, 16 ms (20 ms is the next step's)
    assert times.per_system()["sampler"]["calls"] == 2


class _Cached(LeafSystem):
    """
    .. pydrake_system::

        name: _Cached
        input_ports: []
        output_ports:
        - a
        - b

    Two outputs of one cache entry (5 fake seconds per time value); each output
    adds 1.
    """

    def __init__(self, clock):
        LeafSystem.__init__(self)
        self._clock = clock
        self._entry = self.DeclareCacheEntry(
            description="shared", value_producer=ValueProducer(
                allocate=lambda: AbstractValue.Make(0.0), calc=self._calc_shared),
            prerequisites_of_calc={self.time_ticket()})
        for name in ("a", "b"):
            self.DeclareVectorOutputPort(name, 1, self._calc_output,
                                         prerequisites_of_calc={self.time_ticket()})

    def _calc_shared(self, context, value):
        self._clock.now += 5.0
        value.set_value(context.get_time())

    def _calc_output(self, context, output):
        self._clock.now += 1.0
        output.SetAtIndex(0, self._entry.Eval(context))


def test_a_cache_entry_is_a_call_of_its_own():
    clock = _FakeClock()
    with timed_python_callbacks(clock, cpu_clock=clock) as times:
        system = _Cached(clock)
    context = system.CreateDefaultContext()
    for t in (0.0, 0.5):
        context.SetTime(t)
        assert system.get_output_port(0).Eval(context)[0] == t
        assert system.get_output_port(1).Eval(context)[0] == t
    callbacks = times.per_system()[system.get_name()]["callbacks"]
    # Two time values: the entry computed twice, each output twice.
    assert callbacks["CacheEntry:_calc_shared"] == (2, 10.0, 10.0)
    assert callbacks["VectorOutputPort:_calc_output"] == (4, 4.0, 4.0)
    assert times.per_system()[system.get_name()]["calls"] == 6
