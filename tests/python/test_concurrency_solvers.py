"""Two Python threads on one linear-solver object (issue #10 item 3).

Calls on one solver object are serialized by a mutex in the binding (held
while the GIL is released), so concurrent factorize/solve never corrupt the
CHOLMOD workspace: every answer is right and the run ends in seconds. (Each
call is atomic, a factorize-then-solve sequence is not: threads that factorize
DIFFERENT matrices need one solver each.)
"""
import threading
import time

import numpy as np
import scipy.sparse as sp

from myoscale.mechanics import linear_solvers as ls


def spd_matrix(n, seed):
    rng = np.random.default_rng(seed)
    A = sp.random(n, n, density=0.02, random_state=rng, format="csr")
    return (A @ A.T + n * sp.identity(n)).tocsr()


def test_item3_two_threads_share_one_auto_solver_400x400():
    n, rounds = 400, 20
    s = ls.make_solver("auto")
    A = spd_matrix(n, seed=0)
    problems = []
    for t in range(2):
        b = np.random.default_rng(10 + t).standard_normal(n)
        problems.append((A, b, np.linalg.solve(A.toarray(), b)))
    errors, worst = [], [0.0, 0.0]

    def work(t):
        A, b, x_ref = problems[t]
        try:
            for _ in range(rounds):
                x = s.factorize(A).solve(b)
                worst[t] = max(worst[t], float(np.abs(x - x_ref).max() / np.abs(x_ref).max()))
        except Exception as e:  # noqa: BLE001 - reported below
            errors.append(e)

    t0 = time.monotonic()
    threads = [threading.Thread(target=work, args=(t,)) for t in range(2)]
    for th in threads:
        th.start()
    for th in threads:
        th.join(timeout=60)
    assert not any(th.is_alive() for th in threads), "solver threads hang"
    assert not errors, errors
    assert max(worst) < 1e-10, worst
    assert time.monotonic() - t0 < 30


def test_two_threads_share_one_krylov_solver():
    n = 400
    A = spd_matrix(n, seed=3)
    b = np.ones(n)
    x_ref = np.linalg.solve(A.toarray(), b)
    s = ls.make_solver("krylov", krylov_method="cg", preconditioner="jacobi", tol=1e-12).factorize(A)
    out, errors = [], []

    def work():
        try:
            for _ in range(10):
                out.append(s.solve(b))
        except Exception as e:  # noqa: BLE001
            errors.append(e)

    threads = [threading.Thread(target=work) for _ in range(2)]
    for th in threads:
        th.start()
    for th in threads:
        th.join(timeout=60)
    assert not errors and len(out) == 20
    for x in out:
        np.testing.assert_allclose(x, x_ref, rtol=1e-9, atol=1e-12)
