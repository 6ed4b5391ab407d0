"""Two Python threads on one RVE (issue #10 pattern): the calls serialize on the RVE's lock and
give the serial numbers; an RVE at threads = 10**5 works (capped at max_threads)."""
import threading

import numpy as np

from myoscale import rve


def test_two_threads_on_one_rve_give_the_serial_results():
    r = rve.RVE.honeycomb(5, 2, "thick", ct="ct_eq67", fibre="muscle_matrix_sec6_3", threads=10**5)
    F = [np.diag([1.03, 1.0, 0.98]), rve.F0_TEST]
    serial = [r.response(f).A9 for f in F]
    out = [None, None]

    def work(k):
        out[k] = r.response(F[k]).A9

    ts = [threading.Thread(target=work, args=(k,)) for k in range(2)]
    for t in ts:
        t.start()
    for t in ts:
        t.join()
    for a, b in zip(out, serial):
        assert np.max(np.abs(a - b)) <= 1e-12 * np.max(np.abs(b))
