"""Bad input to every public callable of myoscale.excitation.monodomain and
myoscale.plots.monodomain (issue #10): a typed myoscale error naming the argument."""
import numpy as np
import pytest

import myoscale
from myoscale import InputError, MemoryBudgetError, StabilityError
from myoscale.excitation import monodomain as mono
from myoscale.meshfree import grid_nodes

from _bad_input import Case, run_case

M = "myoscale.excitation.monodomain."
P = "myoscale.plots.monodomain."
S = (0.3, 0.5, 0.3)
EY = (0.0, 1.0, 0.0)


def _small():
    return mono.Monodomain.box((3, 7, 3), S, fibres=EY)


def _run(**kw):
    args = dict(t_end=0.1, zones=mono.slab(1, -1.0, 0.5))
    args.update(kw)
    return _small().run("S3", **args)


def _plot(**kw):
    from myoscale.plots import monodomain as pm
    m = _small()
    args = dict(model=m, arrival=np.zeros(m.n_nodes))
    args.update(kw)
    return pm.arrival_slices(**args)


CASES = [
    Case(M + "MonodomainParameters", lambda: mono.MonodomainParameters(d22=0.0), InputError, r"monodomain\.d22",
         "conductivity not positive"),
    Case(M + "MonodomainParameters", lambda: mono.MonodomainParameters(d11="1"), InputError, "d11", "string"),
    Case(M + "slab", lambda: mono.slab(3, 0.0, 1.0), InputError, "axis", "axis >= dim"),
    Case(M + "slab", lambda: mono.slab(1, 2.0, 1.0), InputError, "lo", "reversed"),
    Case(M + "slab", lambda: mono.slab(1, np.nan, 1.0), InputError, "lo", "nan"),
    Case(M + "box", lambda: mono.box([0.0, 1.0], [1.0, 0.0]), InputError, "lo", "reversed"),
    Case(M + "box", lambda: mono.box([0.0, 1.0], [1.0]), InputError, "hi", "shape"),
    Case(M + "ball", lambda: mono.ball([0.0, 0.0, 0.0], -1.0), InputError, "radius", "negative"),
    Case(M + "ball", lambda: mono.ball("abc", 1.0), InputError, "center", "string"),
    Case(M + "points", lambda: mono.points(np.zeros(3), 0.5), InputError, "centers", "1D"),
    Case(M + "fibre_triad", lambda: mono.fibre_triad([0.0, 0.0, 0.0]), InputError, "e1", "zero vector"),
    Case(M + "fibre_triad", lambda: mono.fibre_triad([1.0, 1.0, 0.0]), InputError, r"e1.*unit", "not unit"),
    Case(M + "conductivity_tensor", lambda: mono.conductivity_tensor([0.0, 1.0, 0.0], {"d33": -1.0}), InputError,
         r"monodomain\.d33", "negative conductivity"),
    Case(M + "conductivity_tensor", lambda: mono.conductivity_tensor(np.ones(4) / 2), InputError, "e1", "4 entries"),
    Case(M + "Monodomain", lambda: mono.Monodomain.box((3, 7, 3), S, fibres=(0.0, 2.0, 0.0)), InputError,
         r"fibres\[0\].*unit", "non-unit fibre"),
    Case(M + "Monodomain", lambda: mono.Monodomain.box((3, 7, 3), S, fibres=(0.0, 0.0, 0.0)), InputError,
         r"fibres\[0\].*zero", "zero fibre"),
    Case(M + "Monodomain", lambda: mono.Monodomain.box((3, 7, 3), S, fibres=np.ones((5, 3))), InputError,
         "fibres", "wrong shape"),
    Case(M + "Monodomain", lambda: mono.Monodomain.box((3, 7, 3), S), InputError, "fibres", "missing in 3D"),
    Case(M + "Monodomain", lambda: mono.Monodomain.box((3, 7, 3), S, fibres=(np.nan, 1.0, 0.0)), InputError,
         "fibres", "nan"),
    Case(M + "Monodomain", lambda: mono.Monodomain.box((3, 7, 3), S, fibres=EY, conductivity={"d11": 0.0}),
         InputError, r"monodomain\.d11", "zero conductivity"),
    Case(M + "Monodomain", lambda: mono.Monodomain.box((3, 7, 3), S, fibres=EY, mass="diagonal"), InputError,
         "mass", "unknown mass"),
    Case(M + "Monodomain", lambda: mono.Monodomain.box((3, 7, 3), S, fibres=EY, threads=-1), InputError,
         "threads", "negative threads"),
    Case(M + "Monodomain", lambda: mono.Monodomain.box((3, 7, 3), S, fibres=EY, gauss=0), InputError,
         "gauss", "gauss 0"),
    Case(M + "Monodomain", lambda: mono.Monodomain(grid_nodes((4,), 1.0), [[0.0]], [[0.0]]), InputError,
         "cell_lo", "empty cell"),
    Case(M + "Monodomain", lambda: mono.Monodomain("nodes", [[0.0]], [[1.0]]), InputError, "nodeset", "not a NodeSet"),
    Case(M + "Monodomain", lambda: mono.Monodomain.voxels(np.zeros((4, 3)), -0.3, fibres=EY), InputError,
         "spacing", "negative spacing"),
    Case(M + "Monodomain", lambda: mono.Monodomain.box((10 ** 4, 10 ** 3, 10 ** 3), S, fibres=EY),
         MemoryBudgetError, "memory budget", "10^10 nodes"),
    Case(M + "Monodomain", lambda: _run(dt=1.0), StabilityError, r"bound", "dt above the bound"),
    Case(M + "Monodomain", lambda: _run(zones=mono.slab(1, 0.1, 0.4)), InputError, r"zones\[0\].*no node",
         "zone without nodes"),
    Case(M + "Monodomain", lambda: _run(zones="slab"), InputError, "zones", "zones a string"),
    Case(M + "Monodomain", lambda: _run(event_times=[0.5, 0.2], event_zones=[0, 0]), InputError, "event_times",
         "events out of time order"),
    Case(M + "Monodomain", lambda: _run(event_times=[0.5], event_zones=[3]), InputError, "event_zones",
         "no such zone"),
    Case(M + "Monodomain", lambda: _run(event_times=[0.5], event_zones=[0.5]), InputError, "event_zones",
         "float zone"),
    Case(M + "Monodomain", lambda: _run(event_times=[0.5, 1.0], event_zones=[0]), InputError, "event_zones",
         "lengths differ"),
    Case(M + "Monodomain", lambda: _run(t_end=-1.0), InputError, "t_end", "negative t_end"),
    Case(M + "Monodomain", lambda: _run(t_end="1"), InputError, "t_end", "string t_end"),
    Case(M + "Monodomain", lambda: _run(stimulus_current=np.inf), InputError, "stimulus_current", "inf"),
    Case(M + "Monodomain", lambda: _run(scheme="rk4"), InputError, "scheme", "unknown scheme"),
    Case(M + "Monodomain", lambda: _run(probes=np.zeros((2, 2))), InputError, "probes", "probe shape"),
    Case(M + "Monodomain", lambda: _run(interpolate="yes"), InputError, "interpolate", "string flag"),
    Case(M + "Monodomain", lambda: _run(snapshot_times=[5.0]), InputError, "snapshot_times", "after t_end"),
    Case(M + "Monodomain", lambda: _run(t_end=1e16), InputError, "t_end", "too many steps"),
    Case(M + "Monodomain", lambda: _run(progress=3), InputError, "progress", "not callable"),
    Case(M + "write_vtk", lambda: mono.write_vtk(_small(), "result", "."), InputError, "result", "not a result"),
    Case(M + "write_vtk", lambda: mono.write_vtk("m", None, "."), InputError, "model", "not a model"),
    Case(M + "write_vtk", lambda: mono.write_vtk(_small(), _run(), "/nonexistent/folder"), InputError, "folder",
         "missing folder"),
    Case(P + "arrival_slices", lambda: _plot(arrival=np.zeros(3)), InputError, "arrival", "wrong length"),
    Case(P + "arrival_slices", lambda: _plot(model="m"), InputError, "model", "not a model"),
    Case(P + "arrival_slices", lambda: _plot(axis=5), InputError, "axis", "axis out of range"),
]

EXEMPT = {
    M + "MonodomainResult": "result container built by Monodomain.run",
    M + "StabilityBound": "result container built by Monodomain.stability",
}


@pytest.mark.parametrize("case", CASES, ids=str)
def test_bad_input(case):
    run_case(case)


def test_memory_budget_refuses_a_long_run_with_many_probes():
    m = _small()
    myoscale.set_memory_budget(5e7)
    try:
        with pytest.raises(MemoryBudgetError, match="monodomain run"):
            m.run("S3", t_end=1e4, zones=mono.slab(1, -1.0, 0.5), probes=m.nodes[:50])
    finally:
        myoscale.set_memory_budget(None)
