"""Bad input of myoscale.mechanics.linear_solvers (issue #10; format of _bad_input.py)."""
import numpy as np
import pytest
import scipy.sparse as sp

from myoscale import InputError, SolverError
from myoscale.mechanics import linear_solvers as ls

from _bad_input import Case, run_case

L = "myoscale.mechanics.linear_solvers."
SPD = (sp.diags([-1.0, 2.0, -1.0], [-1, 0, 1], shape=(6, 6))).tocsr()


def _factored():
    return ls.make_solver("cholmod").factorize(SPD)


CASES = [
    Case(L + "SolverOptions", lambda: ls.SolverOptions(tol="small"), InputError, r"\.tol", "tol string"),
    Case(L + "SolverOptions", lambda: ls.SolverOptions(max_iterations=2.5), InputError, "max_iterations",
         "float count"),
    Case(L + "SolverOptions", lambda: ls.SolverOptions(tolerance=1e-8), InputError, "tolerance", "unknown field"),
    Case(L + "SolverOptions", lambda: ls.SolverOptions(sticky_fallback=1), InputError, "sticky_fallback", "int bool"),
    Case(L + "SolverOptions", lambda: ls.SolverOptions(tol=float("nan")).validate(), InputError, "tol", "nan"),
    Case(L + "make_solver", lambda: ls.make_solver("lu"), InputError, "kind", "unknown kind"),
    Case(L + "make_solver", lambda: ls.make_solver(3), InputError, "kind", "kind int"),
    Case(L + "make_solver", lambda: ls.make_solver("krylov", tol=0.0), InputError, "tol", "tol 0"),
    Case(L + "make_solver", lambda: ls.make_solver("krylov", tol=float("inf")), InputError, "tol", "tol inf"),
    Case(L + "make_solver", lambda: ls.make_solver("krylov", max_iterations=-1), InputError, "max_iterations",
         "negative count"),
    Case(L + "make_solver", lambda: ls.make_solver("krylov", max_iterations=10**30), InputError, "max_iterations",
         "huge count"),
    Case(L + "make_solver", lambda: ls.make_solver(ordering="rcm"), InputError, "ordering", "bad ordering"),
    Case(L + "make_solver", lambda: ls.make_solver(apply_precision="half"), InputError, "apply_precision",
         "bad apply precision"),
    Case(L + "make_solver", lambda: ls.make_solver(refinement_steps=1000), InputError, "refinement_steps",
         "too many steps"),
    Case(L + "LinearSolver", lambda: ls.LinearSolver("auto", {"tol": 1e-8}), InputError, "options", "dict options"),
    Case(L + "LinearSolver", lambda: ls.make_solver().factorize(np.ones((3, 4))), InputError, "square",
         "non-square"),
    Case(L + "LinearSolver", lambda: ls.make_solver().factorize(np.ones(3)), InputError, "2D", "1D matrix"),
    Case(L + "LinearSolver", lambda: ls.make_solver().factorize(np.zeros((0, 0))), InputError, "row", "empty"),
    Case(L + "LinearSolver", lambda: ls.make_solver().factorize(np.array([["a"]])), InputError, "real", "strings"),
    Case(L + "LinearSolver", lambda: ls.make_solver().factorize(np.diag([1.0, np.nan])), InputError, "non-finite",
         "nan entry"),
    Case(L + "LinearSolver", lambda: ls.make_solver("cholmod").factorize(np.zeros((3, 3))), SolverError, "singular",
         "empty: singular"),
    Case(L + "LinearSolver", lambda: ls.make_solver("umfpack").factorize(np.array([[1.0, 1.0], [1.0, 1.0]])),
         SolverError, "singular", "singular"),
    Case(L + "LinearSolver", lambda: ls.make_solver().solve(np.ones(6)), InputError, "factorize", "no factor"),
    Case(L + "LinearSolver", lambda: _factored().solve(np.ones(5)), InputError, "b", "b shape"),
    Case(L + "LinearSolver", lambda: _factored().solve(np.full(6, np.inf)), InputError, "b", "b inf"),
    Case(L + "LinearSolver", lambda: _factored().solve("b"), InputError, "b", "b string"),
    Case(L + "LinearSolver", lambda: _factored().set_iterative_tolerance("x"), InputError, "tol", "tol string"),
    Case(L + "LinearSolver", lambda: _factored().set_iterative_tolerance(2.0), InputError, "tol", "tol > 1"),
    Case(L + "solve", lambda: ls.solve(np.ones(3), np.ones(3)), InputError, "2D", "A 1D"),
    Case(L + "solve", lambda: ls.solve(SPD, np.ones(6), kind="qr"), InputError, "kind", "bad kind"),
    Case(L + "solve", lambda: ls.solve(SPD, np.ones((6, 1, 1))), InputError, "b", "b 3D"),
]

EXEMPT = {
    L + "SolverInfo": "result container built by the package",
}


@pytest.mark.parametrize("case", CASES, ids=str)
def test_bad_input(case):
    run_case(case)
