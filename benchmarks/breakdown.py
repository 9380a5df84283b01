"""Per-period cost breakdown: what each Python system costs inside the simulation loop.

:func:`timed_python_callbacks` wraps, while it is active, every callback a
Python ``LeafSystem`` declares (output-port calcs and events: the
``LeafSystem.Declare*`` methods of :data:`_CALLBACK_ARGUMENT`) in a timer, so
a diagram BUILT inside it reports, per system, how often Drake called into it
and how long it spent there. Times are exclusive: when a callback evaluates
an input port that calls another Python system, that time is the other
system's (a stack of running timers subtracts it). A cache entry's calc
(``DeclareCacheEntry``) is a call into Python of its own and is timed as one
(``CacheEntry:<calc>``).

:func:`breakdown_run` times one run of such a diagram between two runs of its
floor (bracketed as every other figure here) and returns per system: calls
per simulated second, share of the run's wall time, microseconds per call;
and beside them the floor's share (the plant and everything C++, measured in
the same run) and the rest: pydrake's per-step dispatch into every Python
system, the framework's event handling and the closed loop's own physics
beyond the floor's. The timers cost about 1 us per call (``timer_overhead_us``
measures it in the same run); at the 250-1000 calls per simulated second
here that is well under 1 % of the wall time.
"""

import contextlib
import functools
import time

from pydrake.systems.framework import LeafSystem, ValueProducer

from common import walk_systems

__all__ = ["timed_python_callbacks", "CallbackTimes", "breakdown_run", "format_breakdown"]

#: LeafSystem.Declare* methods whose callback is timed: (positional index of the
#: callback after self, its keyword name).
_CALLBACK_ARGUMENT = {
    "DeclareVectorOutputPort": (2, "calc"),
    "DeclareAbstractOutputPort": (2, "calc"),
    "DeclarePeriodicDiscreteUpdateEvent": (2, "update"),
    "DeclarePeriodicUnrestrictedUpdateEvent": (2, "update"),
    "DeclarePeriodicPublishEvent": (2, "publish"),
    "DeclarePerStepDiscreteUpdateEvent": (0, "update"),
    "DeclarePerStepUnrestrictedUpdateEvent": (0, "update"),
    "DeclarePerStepPublishEvent": (0, "publish"),
    "DeclareForcedPublishEvent": (0, "publish"),
}


class CallbackTimes:
    """Calls and exclusive seconds per (system, callback) of the systems built while
    :func:`timed_python_callbacks` was active."""

    def __init__(self, clock=time.perf_counter, cpu_clock=time.process_time):
        self.clock = clock          # wall seconds; injectable for the tests
        self.cpu_clock = cpu_clock  # the process's CPU seconds (not counting waits for a core)
        self.systems = {}   # id(system) -> system
        self.calls = {}     # (id(system), callback name) -> count
        self.seconds = {}   # (id(system), callback name) -> exclusive wall seconds
        self.cpu_seconds = {}  # (id(system), callback name) -> exclusive CPU seconds
        self._stack = []    # [wall, cpu] time of the children of each running timer

    def reset(self):
        for key in self.calls:
            self.calls[key] = 0
            self.seconds[key] = 0.0
            self.cpu_seconds[key] = 0.0

    def wrap(self, system, name, callback):
        key = (id(system), name)
        self.systems[id(system)] = system
        self.calls.setdefault(key, 0)
        self.seconds.setdefault(key, 0.0)
        self.cpu_seconds.setdefault(key, 0.0)
        stack, calls, seconds, clock = self._stack, self.calls, self.seconds, self.clock
        cpu_seconds, cpu_clock = self.cpu_seconds, self.cpu_clock

        @functools.wraps(callback)
        def timed(*args):
            children = [0.0, 0.0]
            stack.append(children)
            start, cpu_start = clock(), cpu_clock()
            try:
                return callback(*args)
            finally:
                elapsed, cpu_elapsed = clock() - start, cpu_clock() - cpu_start
                stack.pop()
                calls[key] += 1
                seconds[key] += elapsed - children[0]
                cpu_seconds[key] += cpu_elapsed - children[1]
                if stack:
                    stack[-1][0] += elapsed
                    stack[-1][1] += cpu_elapsed
        return timed

    def per_system(self, names=None):
        """{system name: {class, calls, seconds, cpu_seconds, callbacks: {name: (calls,
        seconds, cpu_seconds)}}}.

        ``names``: {id(system): name} to use (e.g. the path in a diagram); default
        the system's own name."""
        out = {}
        for (system_id, name), count in self.calls.items():
            system = self.systems[system_id]
            label = (names or {}).get(system_id) or system.get_name()
            row = out.setdefault(label, {"class": type(system).__name__,
                                         "calls": 0, "seconds": 0.0, "cpu_seconds": 0.0,
                                         "callbacks": {}})
            row["calls"] += count
            row["seconds"] += self.seconds[(system_id, name)]
            row["cpu_seconds"] += self.cpu_seconds[(system_id, name)]
            row["callbacks"][name] = (count, self.seconds[(system_id, name)],
                                      self.cpu_seconds[(system_id, name)])
        return out


def _callback_name(callback, method):
    name = getattr(callback, "__name__", None) or type(callback).__name__
    return f"{method.replace('Declare', '')}:{name}"


@contextlib.contextmanager
def timed_python_callbacks(clock=time.perf_counter, cpu_clock=time.process_time):
    """Context manager: systems built inside it have their callbacks timed; yields
    the :class:`CallbackTimes`. The patch of ``LeafSystem`` is undone on exit (the
    systems built keep their timers)."""
    times = CallbackTimes(clock, cpu_clock)
    originals = {}
    for method, (index, keyword) in _CALLBACK_ARGUMENT.items():
        original = getattr(LeafSystem, method)
        originals[method] = original

        def patched(self, *args, __original=original, __method=method, __index=index,
                    __keyword=keyword, **kwargs):
            if __keyword in kwargs:
                kwargs[__keyword] = times.wrap(
                    self, _callback_name(kwargs[__keyword], __method), kwargs[__keyword])
            elif len(args) > __index and callable(args[__index]):
                args = list(args)
                args[__index] = times.wrap(self, _callback_name(args[__index], __method),
                                           args[__index])
            return __original(self, *args, **kwargs)

        setattr(LeafSystem, method, patched)
    # Cache entries: the calc is given to a ValueProducer before DeclareCacheEntry
    # names its system, so it is wrapped in a forwarder that gets its timer then.
    pending = {}
    original_producer_init = ValueProducer.__init__
    original_declare_cache_entry = LeafSystem.DeclareCacheEntry

    def producer_init(self, allocate, calc):
        forward = _CacheCalc(calc)
        pending[id(self)] = (self, forward)
        original_producer_init(self, allocate=allocate, calc=forward)

    def declare_cache_entry(self, *args, **kwargs):
        producer = kwargs.get("value_producer", args[1] if len(args) > 1 else None)
        _, forward = pending.pop(id(producer), (None, None))
        if forward is not None:
            forward.timed = times.wrap(self, _callback_name(forward.calc, "CacheEntry"),
                                       forward.calc)
        return original_declare_cache_entry(self, *args, **kwargs)

    ValueProducer.__init__ = producer_init
    LeafSystem.DeclareCacheEntry = declare_cache_entry
    try:
        yield times
    finally:
        for method, original in originals.items():
            setattr(LeafSystem, method, original)
        ValueProducer.__init__ = original_producer_init
        LeafSystem.DeclareCacheEntry = original_declare_cache_entry


class _CacheCalc:
    """A cache entry's calc, timed once its system is known."""

    def __init__(self, calc):
        self.calc = calc
        self.timed = calc

    def __call__(self, context, value):
        return self.timed(context, value)


def _timer_overhead_us(calls=20000):
    """What one timer costs around an empty callback, us (measured, not assumed)."""
    times = CallbackTimes()
    marker = LeafSystem()
    plain = lambda *args: None  # noqa: E731
    timed = times.wrap(marker, "overhead", plain)
    start = time.perf_counter()
    for _ in range(calls):
        plain(None, None)
    bare = time.perf_counter() - start
    start = time.perf_counter()
    for _ in range(calls):
        timed(None, None)
    return max(0.0, (time.perf_counter() - start - bare) / calls * 1e6)


def breakdown_run(*, timed_case, times, floor_case, time_advance_wall_cpu):
    """One bracketed, instrumented run: floor, ``timed_case`` (built inside
    :func:`timed_python_callbacks`, which yielded ``times``), floor.

    Returns {wall_s_per_simulated_s, floor_wall_s_per_simulated_s, ratio_to_floor,
    floor_share, python_share, rest_share, systems: {name: {class, calls_per_simulated_s,
    share_of_wall, us_per_call, callbacks}}, timer_overhead_us}. Shares are of the
    timed run's wall time; ``floor_share`` is the floor's wall time (the mean of the
    two runs) for the same simulated time over the case's.
    """
    before = time_advance_wall_cpu(floor_case)
    times.reset()
    rate, cpu_rate, simulator = time_advance_wall_cpu(timed_case)
    after = time_advance_wall_cpu(floor_case)
    simulated = simulator.get_context().get_time()
    wall, cpu = simulated / rate, simulated / cpu_rate
    floor_rate = 0.5 * (before[0] + after[0])
    floor_cpu_rate = 0.5 * (before[1] + after[1])
    # Systems by their path below the root diagram ("controller", "task/latch").
    paths = {id(system): path.split("/", 1)[-1]
             for path, system in walk_systems(timed_case.diagram)}
    systems = {}
    for name, row in sorted(times.per_system(paths).items(), key=lambda kv: -kv[1]["seconds"]):
        systems[name] = {
            "class": row["class"],
            "calls_per_simulated_s": row["calls"] / simulated,
            "share_of_wall": row["seconds"] / wall,
            "share_of_cpu": row["cpu_seconds"] / cpu,
            "us_per_call": row["seconds"] / row["calls"] * 1e6 if row["calls"] else 0.0,
            "cpu_us_per_call": (row["cpu_seconds"] / row["calls"] * 1e6 if row["calls"]
                                else 0.0),
            "callbacks": {cb: {"calls_per_simulated_s": c / simulated,
                               "share_of_wall": s / wall, "share_of_cpu": s_cpu / cpu}
                          for cb, (c, s, s_cpu) in row["callbacks"].items() if c},
        }
    python_share = sum(row["share_of_wall"] for row in systems.values())
    python_cpu_share = sum(row["share_of_cpu"] for row in systems.values())
    floor_share = rate / floor_rate
    floor_cpu_share = cpu_rate / floor_cpu_rate
    return {
        "wall_s_per_simulated_s": 1.0 / rate,
        "floor_wall_s_per_simulated_s": 1.0 / floor_rate,
        "ratio_to_floor": floor_share,
        "floor_share": floor_share,
        "python_share": python_share,
        "rest_share": 1.0 - floor_share - python_share,
        # The same from the process's CPU time (what a busy machine disturbs least).
        "cpu_s_per_simulated_s": 1.0 / cpu_rate,
        "cpu_ratio_to_floor": floor_cpu_share,
        "floor_cpu_share": floor_cpu_share,
        "python_cpu_share": python_cpu_share,
        "rest_cpu_share": 1.0 - floor_cpu_share - python_cpu_share,
        "systems": systems,
        "timer_overhead_us": _timer_overhead_us(),
    }


def format_breakdown(title, report):
    """The breakdown as text lines."""
    lines = [f"Per-period cost breakdown: {title} (one instrumented run between two floor "
             f"runs; {1e3 * report['wall_s_per_simulated_s']:.0f} ms wall per simulated s, "
             f"ratio to floor {report['ratio_to_floor']:.3f}, CPU {report['cpu_ratio_to_floor']:.3f})",
             f"  {'system':44s} {'calls/sim s':>11s} {'wall share':>10s} {'CPU share':>9s} "
             f"{'us/call':>8s}"]
    lines.append(f"  {'floor: plant + C++ systems (same run)':44s} {'':>11s} "
                 f"{100 * report['floor_share']:9.1f}% {100 * report['floor_cpu_share']:8.1f}%")
    for name, row in report["systems"].items():
        label = f"{name} ({row['class']})"
        lines.append(f"  {label[:44]:44s} {row['calls_per_simulated_s']:11.0f} "
                     f"{100 * row['share_of_wall']:9.1f}% {100 * row['share_of_cpu']:8.1f}% "
                     f"{row['us_per_call']:8.1f}")
    lines.append(f"  {'rest: dispatch, events, physics > floor':44s} {'':>11s} "
                 f"{100 * report['rest_share']:9.1f}% {100 * report['rest_cpu_share']:8.1f}%")
    lines.append(f"  (timer overhead {report['timer_overhead_us']:.2f} us per call)")
    return lines
