"""Bad-input cases of the coupled pipeline: myoscale.coupling and myoscale.plots.pipeline (issue #10)."""
import numpy as np
import pytest

from myoscale import InputError, MemoryBudgetError, StabilityError, coupling, set_memory_budget
from myoscale.chemistry import ArrivalLists
from myoscale.excitation import cable_tree as ct
from myoscale.excitation import monodomain as md
from myoscale.plots import pipeline as plots

from _bad_input import Case, run_case

_M = {}


def _model():
    if "m" not in _M:
        _M["m"] = md.Monodomain.box((3, 5, 3), (0.3, 0.5, 0.3), fibres=[0, 1, 0], threads=1)
    return _M["m"]


def _excite(**kw):
    args = dict(t_end=0.3, event_times=[0.0], event_zones=[0])
    args.update(kw)
    return coupling.excite(_model(), [md.slab(1, 0.5, 1.5)], **args)


def _budget(call):
    set_memory_budget(100)
    try:
        return call()
    finally:
        set_memory_budget(None)


_AL = ArrivalLists(np.array([0, 1]), np.array([1.0]))
_YG = ct.resample(ct.y_tree(), 0.1)
_NODES = np.stack(np.meshgrid(*[np.arange(n) * h for n, h in zip((3, 5, 3), (0.3, 0.5, 0.3))], indexing="ij"),
                  -1).reshape(-1, 3)
_T = np.arange(3.0)

CASES = [
    Case("myoscale.coupling.stimulus_times", lambda: coupling.stimulus_times(0.0), InputError, "interval"),
    Case("myoscale.coupling.stimulus_times", lambda: coupling.stimulus_times(5.0, stop=np.nan), InputError, "stop"),
    Case("myoscale.coupling.stimulus_times", lambda: coupling.stimulus_times("5"), InputError, "interval", "string"),
    Case("myoscale.coupling.s1_to_ms", lambda: coupling.s1_to_ms([np.inf]), InputError, "t_s1"),
    Case("myoscale.coupling.ms_to_s1", lambda: coupling.ms_to_s1([np.nan]), InputError, "t_ms"),
    Case("myoscale.coupling.ms_to_s1", lambda: coupling.ms_to_s1("1"), InputError, "t_ms", "string"),
    Case("myoscale.coupling.nerve_events", lambda: coupling.nerve_events("grid", [0.0], 1.0), InputError, "grid"),
    Case("myoscale.coupling.nerve_events", lambda: coupling.nerve_events(_YG, [0.0], -1.0), InputError, "t_end"),
    Case("myoscale.coupling.nerve_events", lambda: coupling.nerve_events(_YG, [1.0, 0.5], 2.0), InputError,
         "stimulus_onsets must be strictly increasing", "unsorted stimuli"),
    Case("myoscale.coupling.nerve_events", lambda: coupling.nerve_events(_YG, [2.0], 2.0), InputError,
         "not before t_end", "stimulus at t_end"),
    Case("myoscale.coupling.nerve_events", lambda: coupling.nerve_events(_YG, [0.0], 1.0, dt=0.0055), StabilityError,
         "cable bound", "dt above the tree's bound"),
    Case("myoscale.coupling.nerve_events", lambda: coupling.nerve_events(_YG, [[0.0]], 1.0), InputError,
         "stimulus_times_ms", "2-D times"),
    Case("myoscale.coupling.junction_zones", lambda: coupling.junction_zones([[5.0, 1.0, 0.3]], _NODES, 1.0),
         InputError, "nerve ending 0 .* outside the muscle", "ending beside the muscle"),
    Case("myoscale.coupling.junction_zones", lambda: coupling.junction_zones([[0.3, 1.0]], _NODES, 1.0),
         InputError, "ending_positions", "2 columns"),
    Case("myoscale.coupling.junction_zones", lambda: coupling.junction_zones([[0.3, 1.0, 0.3]], _NODES, np.nan),
         InputError, "junction_y"),
    Case("myoscale.coupling.junction_zones", lambda: coupling.junction_zones([[0.3, 1.0, 0.3]], _NODES, 1.0, 0.0),
         InputError, "radius"),
    Case("myoscale.coupling.junction_zones", lambda: coupling.junction_zones([[0.3, 1.0, 0.3]], "nodes", 1.0),
         InputError, "nodes", "string nodes"),
    Case("myoscale.coupling.nmj_events_to_zones", lambda: coupling.nmj_events_to_zones("ab", [0]), InputError,
         "ending_events"),
    Case("myoscale.coupling.nmj_events_to_zones", lambda: coupling.nmj_events_to_zones([[1.0]], [0, 1]), InputError,
         "ending_zone", "length"),
    Case("myoscale.coupling.nmj_events_to_zones", lambda: coupling.nmj_events_to_zones([[1.0]], [-1]), InputError,
         "ending_zone", "negative"),
    Case("myoscale.coupling.nmj_events_to_zones", lambda: coupling.nmj_events_to_zones([[np.nan]], [0]), InputError,
         r"ending_events\[0\]", "non-finite"),
    Case("myoscale.coupling.output_times", lambda: coupling.output_times(-1.0), InputError, "t_end"),
    Case("myoscale.coupling.output_times", lambda: coupling.output_times(60.0, 0.0), InputError, "interval"),
    Case("myoscale.coupling.excite", lambda: coupling.excite("model", [], t_end=1.0, event_times=[], event_zones=[]),
         InputError, "model"),
    Case("myoscale.coupling.excite", lambda: _excite(t_end=np.nan), InputError, "t_end"),
    Case("myoscale.coupling.excite", lambda: _excite(dt=0.5), StabilityError, "dt", "explicit step above the bound"),
    Case("myoscale.coupling.excite", lambda: _excite(event_zones=[3]), InputError, "event_zones", "zone index"),
    Case("myoscale.coupling.excite", lambda: _excite(event_zones=[0.5]), InputError, "event_zones", "float zone"),
    Case("myoscale.coupling.excite", lambda: _excite(event_times=[2.0, 1.0], event_zones=[0, 0]), InputError,
         "event_times", "unsorted"),
    Case("myoscale.coupling.excite", lambda: _excite(rearm_level=-1.0), InputError, "rearm_level"),
    Case("myoscale.coupling.excite", lambda: _excite(output_interval=0.0045), InputError, "output_interval",
         "not a multiple"),
    Case("myoscale.coupling.excite", lambda: _excite(probes=[[0.0, 0.0]]), InputError, "probes", "shape"),
    Case("myoscale.coupling.excite", lambda: _excite(threads=-1), InputError, "threads"),
    Case("myoscale.coupling.excite", lambda: _excite(checkpoint_every=0), InputError, "checkpoint_every"),
    Case("myoscale.coupling.excite", lambda: _budget(lambda: _excite()), MemoryBudgetError, "excitation",
         "memory budget"),
    Case("myoscale.coupling.activation_at_outputs", lambda: coupling.activation_at_outputs([[1.0]], 1.0), InputError,
         "pulses"),
    Case("myoscale.coupling.activation_at_outputs", lambda: coupling.activation_at_outputs(_AL, 1.0, dt=0.007),
         InputError, "output_interval", "not a multiple"),
    Case("myoscale.coupling.activation_at_outputs", lambda: coupling.activation_at_outputs(_AL, -1.0), InputError,
         "t_end"),
    Case("myoscale.coupling.activation_at_outputs", lambda: coupling.activation_at_outputs(_AL, 1.0, params="frog"),
         InputError, "frog|set"),
    Case("myoscale.coupling.reaction_force", lambda: coupling.reaction_force(np.zeros((3, 2))), InputError,
         "reactions"),
    Case("myoscale.coupling.reaction_force", lambda: coupling.reaction_force(np.zeros((3, 3)), axis=3), InputError,
         "axis"),
    Case("myoscale.coupling.unit_forces", lambda: coupling.unit_forces(_T, np.zeros((2, 2)), [0, 1], np.ones(2)),
         InputError, "alpha"),
    Case("myoscale.coupling.unit_forces", lambda: coupling.unit_forces(_T, np.zeros((3, 2)), [0.0, 1.0], np.ones(2)),
         InputError, "labels", "integer"),
    Case("myoscale.coupling.unit_forces", lambda: coupling.unit_forces(_T, np.zeros((3, 2)), np.array([0, 2]),
                                                                       np.ones(2), n_units=2), InputError, "labels"),
    Case("myoscale.coupling.unit_forces", lambda: coupling.unit_forces(_T, np.zeros((3, 2)), np.array([0, 1]),
                                                                       [1.0, np.nan]), InputError, "weights"),
    Case("myoscale.coupling.unit_forces", lambda: coupling.unit_forces(_T, np.zeros((3, 2)), np.array([0, 1]),
                                                                       [1.0, -1.0]), InputError, "weights"),
    Case("myoscale.coupling.unit_forces", lambda: _budget(lambda: coupling.unit_forces(
        _T, np.zeros((3, 2)), np.array([0, 1]), np.ones(2), n_units=10**6)), MemoryBudgetError, "unit forces"),
    Case("myoscale.plots.pipeline.motor_units_figure",
         lambda: plots.motor_units_figure(_T, {}, [5.0], {}), InputError, "unit_forces", "empty"),
    Case("myoscale.plots.pipeline.motor_units_figure",
         lambda: plots.motor_units_figure(_T, {"a": np.zeros((2, 2))}, [5.0], {"a": _T}), InputError,
         r"unit_forces\['a'\]"),
    Case("myoscale.plots.pipeline.motor_units_figure",
         lambda: plots.motor_units_figure(_T, {"a": np.zeros((3, 2))}, [5.0, 6.0], {"a": _T}), InputError, "drives"),
    Case("myoscale.plots.pipeline.rate_coding_figure",
         lambda: plots.rate_coding_figure(_T, {"a": _T[:2]}, [5.0], {"a": 1.0}, {"a": 1.0}), InputError,
         r"forces\['a'\]"),
    Case("myoscale.plots.pipeline.rate_coding_figure",
         lambda: plots.rate_coding_figure(_T, {}, [5.0], {}, {}), InputError, "forces", "empty"),
    Case("myoscale.plots.pipeline.rate_coding_figure",
         lambda: plots.rate_coding_figure(_T, {"a": _T}, [5.0, 10.0], {"a": 1.0}, {"a": 1.0}), InputError,
         "intervals"),
    Case("myoscale.plots.pipeline.probes_figure", lambda: plots.probes_figure(_T, {"a": _T}), InputError,
         r"series\['a'\]"),
    Case("myoscale.plots.pipeline.probes_figure", lambda: plots.probes_figure(_T, {"a": (_T, _T[:1])}), InputError,
         "alpha"),
    Case("myoscale.plots.pipeline.arrival_figure", lambda: plots.arrival_figure(np.zeros((3, 2)), _T), InputError,
         "nodes"),
    Case("myoscale.plots.pipeline.arrival_figure", lambda: plots.arrival_figure(np.zeros((3, 3)), _T[:2]), InputError,
         "arrival"),
]

EXEMPT = {
    "myoscale.coupling.ExcitationResult": "result container built by coupling.excite",
    "myoscale.coupling.ActivationHistory": "result container built by coupling.activation_at_outputs",
}


@pytest.mark.parametrize("case", CASES, ids=str)
def test_bad_input(case):
    run_case(case)
