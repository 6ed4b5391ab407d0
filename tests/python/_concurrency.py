"""Run callables in parallel Python threads (the concurrency tests, issue #10):
every thread must finish (no hang) and none may raise."""
from __future__ import annotations

import threading
from typing import Callable, List, Sequence


def run_in_threads(fns: Sequence[Callable[[], object]], timeout: float = 120.0) -> List[object]:
    """Results of ``fns`` run each in its own thread, in order."""
    out, errors = [None] * len(fns), []

    def run(k):
        try:
            out[k] = fns[k]()
        except BaseException as e:  # noqa: BLE001 - reported below
            errors.append(e)

    threads = [threading.Thread(target=run, args=(k,)) for k in range(len(fns))]
    for t in threads:
        t.start()
    for t in threads:
        t.join(timeout=timeout)
    assert not any(t.is_alive() for t in threads), "a thread hangs"
    assert not errors, errors
    return out


def twice(fn: Callable[[], object]) -> List[object]:
    """``fn`` run in two threads at once."""
    return run_in_threads([fn, fn])
