"""Bad input to every public callable of myoscale.mechanics.solver (issue #10; format: _bad_input.py).

The material callables re-exported by myoscale.mechanics have their cases with the materials
(test_bad_input_materials.py)."""
import numpy as np
import pytest

from myoscale import InputError, MemoryBudgetError
from myoscale import meshfree as mf
from myoscale.mechanics import (Dirichlet, MechanicsModel, NewtonOptions, Pressure, SequenceCheckpoint, Spring,
                                Traction, fixed, prescribed, roller)

from _bad_input import Case, run_case

NODES = mf.grid_nodes((4, 3, 3), 0.5)
_MODEL = []


def model():
    if not _MODEL:
        _MODEL.append(MechanicsModel(NODES, "rubber_5_3"))
    return _MODEL[0]


def left(x):
    return np.isclose(x[:, 0], 0.0)


def right(x):
    return np.isclose(x[:, 0], 1.5)


def solve(conditions=None, **kw):
    kw.setdefault("options", NewtonOptions(load_steps=1))
    return model().solve([fixed(left, "clamp")] if conditions is None else conditions, **kw)


def strings(x):
    return np.full((x.shape[0], 3), "a")


P = "myoscale.mechanics.solver."
CASES = [
    Case(P + "Dirichlet", lambda: solve([Dirichlet(left, (5,))]), InputError, "components", "component 5"),
    Case(P + "Dirichlet", lambda: solve([Dirichlet(left, (0.5,))]), InputError, "components", "float component"),
    Case(P + "Dirichlet", lambda: solve([Dirichlet(3)]), InputError, "where", "where not callable"),
    Case(P + "Dirichlet", lambda: solve([fixed(left), "clamp"]), InputError, "boundary condition 1", "string"),
    Case(P + "fixed", lambda: solve([fixed(lambda x: x[:, 0])]), InputError, "where", "float mask"),
    Case(P + "fixed", lambda: solve([fixed(lambda x: x[:, 0] > 99)]), InputError, "selects no boundary node",
         "empty selection"),
    Case(P + "roller", lambda: roller(left, "w"), InputError, "components", "unknown axis"),
    Case(P + "roller", lambda: roller(left, 5), InputError, "components", "axis 5"),
    Case(P + "prescribed", lambda: prescribed(left, [0, 0, 0], "q"), InputError, "components", "bad components"),
    Case(P + "prescribed", lambda: solve([prescribed(left, "abc")]), InputError, "value", "string value"),
    Case(P + "prescribed", lambda: solve([prescribed(left, [np.nan, 0, 0])]), InputError, "value", "nan"),
    Case(P + "Traction", lambda: solve(tractions=[Traction(right, strings)]), InputError, "traction 0",
         "callable returning strings"),
    Case(P + "Traction", lambda: solve(tractions=[Traction(right, [np.inf, 0, 0])]), InputError, "traction 0",
         "inf"),
    Case(P + "Traction", lambda: solve(tractions=[Traction(right, [1.0, 0])]), InputError, "traction 0",
         "two components"),
    Case(P + "Traction", lambda: solve(tractions=3), InputError, "tractions", "not a list"),
    Case(P + "Pressure", lambda: solve(pressures=[Pressure(right, "1")]), InputError, "pressure 0", "string"),
    Case(P + "Pressure", lambda: solve(pressures=[Pressure(right, np.nan)]), InputError, "pressure 0", "nan"),
    Case(P + "Pressure", lambda: solve(pressures=[Pressure(right, lambda x: np.full(len(x), "p"))]), InputError,
         "pressure 0", "callable returning strings"),
    Case(P + "NewtonOptions", lambda: NewtonOptions(load_steps=0), InputError, "load_steps", "zero"),
    Case(P + "NewtonOptions", lambda: NewtonOptions(load_steps=2.5), InputError, "load_steps", "float"),
    Case(P + "NewtonOptions", lambda: NewtonOptions(threads=-1), InputError, "threads", "negative threads"),
    Case(P + "NewtonOptions", lambda: NewtonOptions(tol_R=np.nan), InputError, "tol_R", "nan"),
    Case(P + "NewtonOptions", lambda: NewtonOptions(linear_solver="lu"), InputError, "linear_solver", "unknown"),
    Case(P + "NewtonOptions", lambda: NewtonOptions(progress=3), InputError, "progress", "not callable"),
    Case(P + "NewtonOptions", lambda: NewtonOptions(store_states="no"), InputError, "store_states", "string"),
    Case(P + "NewtonOptions", lambda: NewtonOptions(method="gmres"), InputError, "method", "unknown method"),
    Case(P + "NewtonOptions", lambda: NewtonOptions(refactor_contraction=2.0), InputError, "refactor_contraction",
         "contraction >= 1"),
    Case(P + "NewtonOptions", lambda: NewtonOptions(refactor_krylov_iterations=0), InputError,
         "refactor_krylov_iterations", "zero"),
    Case(P + "NewtonOptions", lambda: NewtonOptions(refactor_excess=-2.0), InputError,
         "refactor_excess", "negative"),
    Case(P + "NewtonOptions", lambda: NewtonOptions(refactor_excess=float("nan")), InputError,
         "refactor_excess", "nan"),
    Case(P + "NewtonOptions", lambda: NewtonOptions(forcing=0.0), InputError, "forcing", "zero"),
    Case(P + "NewtonOptions", lambda: NewtonOptions(predictor="euler"), InputError, "predictor", "unknown"),
    Case(P + "NewtonOptions", lambda: NewtonOptions(load_step_control="auto"), InputError, "load_step_control",
         "unknown"),
    Case(P + "NewtonOptions", lambda: NewtonOptions(step_target_iterations=0), InputError, "step_target_iterations",
         "zero"),
    Case(P + "NewtonOptions", lambda: NewtonOptions(sequence_refactor_every=-1), InputError,
         "sequence_refactor_every", "negative"),
    Case(P + "NewtonOptions", lambda: NewtonOptions(max_iterations_modified=1.5), InputError,
         "max_iterations_modified", "float"),
    Case(P + "NewtonOptions", lambda: solve(options={"load_steps": 2}), InputError, "options", "dict"),
    Case(P + "NewtonOptions", lambda: solve(options=NewtonOptions(load_steps=10 ** 9)), MemoryBudgetError,
         "stored load steps", "huge load_steps with store_states"),
    Case(P + "NewtonOptions", lambda: NewtonOptions(load_steps=10 ** 12), InputError, "load_steps", "above 2^31"),
    Case(P + "MechanicsModel", lambda: MechanicsModel(NODES.nodes, "rubber_5_3"), InputError, "nodeset", "array"),
    Case(P + "MechanicsModel", lambda: MechanicsModel(mf.grid_nodes((3, 3), 0.5), "rubber_5_3"), InputError,
         "3D", "2D nodes"),
    Case(P + "MechanicsModel", lambda: MechanicsModel(NODES, "rubber_5_3", labels=np.zeros(36) + 0.5),
         InputError, "labels", "float labels"),
    Case(P + "MechanicsModel", lambda: MechanicsModel(NODES, "rubber_5_3", rk_parameters="cubic"), InputError,
         "rk_parameters", "string"),
    Case(P + "MechanicsModel", lambda: MechanicsModel(NODES, "rubber_5_3", threads=-2), InputError, "threads",
         "negative threads"),
    Case(P + "MechanicsModel", lambda: MechanicsModel(NODES, "rubber_5_3", activation=np.full(36, 2.0)),
         InputError, "activation", "activation 2"),
    Case(P + "MechanicsModel", lambda: MechanicsModel(NODES, "rubber_5_3", cells="box"), InputError, "cells",
         "string cells"),
    Case(P + "MechanicsModel", lambda: MechanicsModel(NODES, "rubber_5_3", gradient_drop_tol=-1), InputError,
         "gradient_drop_tol", "negative"),
    Case(P + "MechanicsModel", lambda: (solve(), model().assemble(np.zeros((36, 2))))[1], InputError, "u",
         "u shape"),
    Case(P + "MechanicsModel", lambda: (solve(), model().assemble(np.zeros((36, 3)), load=np.nan))[1], InputError,
         "load", "nan load"),
    Case(P + "MechanicsModel", lambda: model().external_forces(nodal_forces=np.ones((36, 2))), InputError,
         "nodal_forces", "shape"),
    Case(P + "MechanicsModel", lambda: model().external_forces(body_force="g"), InputError, "body_force", "string"),
    Case(P + "MechanicsModel", lambda: solve(initial=np.zeros((36, 2))), InputError, "initial", "initial shape"),
    Case(P + "MechanicsModel", lambda: solve(initial=np.full((36, 3), np.nan)), InputError, "initial", "nan initial"),
    Case(P + "MechanicsModel", lambda: model().set_activation(np.full(35, 0.5)), InputError, "activation",
         "activation length"),
    Case(P + "MechanicsModel", lambda: model().set_activation(np.full(36, 1.5)), InputError, "activation",
         "activation 1.5"),
    Case(P + "MechanicsModel", lambda: model().set_activation(np.full(36, np.nan)), InputError, "activation",
         "nan activation"),
    Case(P + "MechanicsModel", lambda: sequence(times=[1.0, 0.5]), InputError, "times must increase",
         "decreasing times"),
    Case(P + "MechanicsModel", lambda: sequence(times=[]), InputError, "times", "no times"),
    Case(P + "MechanicsModel", lambda: sequence(times=[1.0, np.inf]), InputError, "times", "inf time"),
    Case(P + "MechanicsModel", lambda: sequence(activation=np.zeros((2, 35))), InputError, "activation",
         "activation shape"),
    Case(P + "MechanicsModel", lambda: sequence(activation=lambda t: "a"), InputError, "activation",
         "callable returning a string"),
    Case(P + "MechanicsModel", lambda: sequence(activation=lambda t: np.zeros(3)), InputError, "activation",
         "callable returning the wrong length"),
    Case(P + "MechanicsModel", lambda: sequence(store=[5]), InputError, "store", "store index out of range"),
    Case(P + "MechanicsModel", lambda: sequence(checkpoint={"next": 1}), InputError, "checkpoint",
         "dict checkpoint"),
    Case(P + "MechanicsModel", lambda: sequence(progress=3), InputError, "progress", "progress not callable"),
    Case(P + "Spring", lambda: solve(springs=[Spring(left, -1.0)]), InputError, "stiffness", "negative stiffness"),
    Case(P + "Spring", lambda: solve(springs=[Spring(left, 1.0, "w")]), InputError, "components", "bad axis"),
    Case(P + "Spring", lambda: solve(springs=[Spring(lambda x: x[:, 0] > 99, 1.0)]), InputError, "selects no node",
         "empty selection"),
    Case(P + "Spring", lambda: solve(springs=["spring"]), InputError, "spring 0", "string"),
    Case(P + "SequenceCheckpoint", lambda: sequence(checkpoint=SequenceCheckpoint(1, 1, 1.0, 1.0, np.zeros((3, 3)),
                                                                                  None)),
         InputError, "checkpoint", "state of another size"),
    Case(P + "SequenceCheckpoint", lambda: SequenceCheckpoint.read("/nonexistent/ck.npz"), InputError,
         "not a sequence checkpoint", "missing file"),
]


def _figure(result=None, activation=None, condition="clamp"):
    from myoscale.plots.mechanics import sequence_figure
    res = sequence(times=[1.0, 2.0]) if result is None else result
    return sequence_figure(res, np.zeros(2) if activation is None else activation, condition)


CASES += [
    Case("myoscale.plots.mechanics.sequence_figure", lambda: _figure(result="r"), InputError, "SequenceResult",
         "not a result"),
    Case("myoscale.plots.mechanics.sequence_figure", lambda: _figure(condition="top"), InputError, "condition",
         "unknown condition"),
    Case("myoscale.plots.mechanics.sequence_figure", lambda: _figure(activation=np.zeros(3)), InputError,
         "activation", "wrong length"),
]


def sequence(**kw):
    kw.setdefault("times", [1.0, 2.0])
    kw.setdefault("activation", None)
    kw.setdefault("options", NewtonOptions(load_steps=1))
    return model().sequence([fixed(left, "clamp")], **kw)

EXEMPT = {
    P + "SolveResult": "result container built by MechanicsModel.solve (its state queries: "
                       "test_reliability_mechanics.py)",
    P + "SequenceResult": "result container built by MechanicsModel.sequence",
}


@pytest.mark.parametrize("case", CASES, ids=str)
def test_bad_input(case):
    run_case(case)


def test_parallel_entry_points_accept_huge_thread_counts():
    m = MechanicsModel(NODES, "rubber_5_3", threads=10 ** 5)
    res = m.solve([fixed(left, "clamp")], tractions=[Traction(right, (0.1, 0, 0))],
                  options=NewtonOptions(load_steps=1, threads=10 ** 5))
    ref = model().solve([fixed(left, "clamp")], tractions=[Traction(right, (0.1, 0, 0))],
                        options=NewtonOptions(load_steps=1, threads=1))
    assert res.converged and np.array_equal(res.u, ref.u)
