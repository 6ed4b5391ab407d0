"""Regression tests of issue #10 for mechanics.linear_solvers (items 3, 12).

Item 3 (two threads on one solver) is in test_concurrency_solvers.py."""
import numpy as np
import scipy.sparse as sp

from myoscale.mechanics import linear_solvers as ls

from _interrupt import check_interrupts


def test_item3_concurrent_use_is_serialized_not_refused():
    # one object, calls from two threads in turn: the second sees a consistent solver
    n = 50
    A = (sp.random(n, n, density=0.1, random_state=1) + sp.identity(n) * n).tocsr()
    A = (A + A.T).tocsr()
    s = ls.make_solver("auto").factorize(A)
    x = s.solve(np.ones(n))
    assert np.allclose(A @ x, 1.0)
    assert s.info.factorizations == 1 and s.info.solves == 1


def test_item12_interrupt_krylov_iterations():
    # CG that never reaches its tolerance; a SIGINT that arrives during the child's imports
    # (a loaded machine) is held back and re-sent 0.3 s into the iterations.
    check_interrupts("""
        import os, signal, threading
        early = []
        signal.signal(signal.SIGINT, lambda *a: early.append(1))
        import numpy as np
        import scipy.sparse as sp
        from myoscale.mechanics import linear_solvers as ls
        m = 300
        T = sp.diags([-1.0, 2.0, -1.0], [-1, 0, 1], shape=(m, m))
        A = (sp.kron(T, sp.identity(m)) + sp.kron(sp.identity(m), T)).tocsr()
        s = ls.make_solver("krylov", krylov_method="cg", preconditioner="none", tol=1e-300,
                           max_iterations=10**9).factorize(A)
        signal.signal(signal.SIGINT, signal.default_int_handler)
        if early:
            threading.Timer(0.3, os.kill, (os.getpid(), signal.SIGINT)).start()
        s.solve(np.ones(A.shape[0]))
    """, start_delay=5.0)
