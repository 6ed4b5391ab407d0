"""Interrupt tests (issue #10 item 12): run a long call in a subprocess, send
SIGINT once it has started, and require that it stops within a deadline with
myoscale.Interrupted (a KeyboardInterrupt) rather than after the call ends.

    check_interrupts('''
    from myoscale.excitation import hodgkin_huxley as hh
    hh.solve_cable(length=3, dx=0.001, dt=0.001, t_end=1e4)
    ''')
"""
from __future__ import annotations

import os
import signal
import subprocess
import sys
import textwrap
import time

_PRELUDE = """
import sys, time
import myoscale
sys.stdout.write("READY\\n"); sys.stdout.flush()
try:
{body}
except myoscale.Interrupted as e:
    print("INTERRUPTED", type(e).__name__, "result" if getattr(e, "result", None) is not None else "noresult")
    sys.exit(0)
print("FINISHED")
"""


def check_interrupts(body: str, start_delay: float = 1.0, deadline: float = 2.0, need_result: bool = False) -> str:
    """Run ``body`` (Python source) in a child, SIGINT it ``start_delay`` s after
    it is ready, and assert it reports Interrupted within ``deadline`` s.
    Returns the child's stdout."""
    code = _PRELUDE.format(body=textwrap.indent(textwrap.dedent(body).strip(), "    "))
    env = dict(os.environ, PYTHONUNBUFFERED="1")
    p = subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                         text=True, env=env)
    try:
        line = p.stdout.readline()
        assert line.strip() == "READY", f"child did not start: {line!r} {p.stderr.read()}"
        time.sleep(start_delay)
        assert p.poll() is None, f"the call finished before the interrupt: {p.communicate()}"
        t0 = time.monotonic()
        p.send_signal(signal.SIGINT)
        try:
            out, err = p.communicate(timeout=deadline + 5.0)
        except subprocess.TimeoutExpired:
            p.kill()
            raise AssertionError(f"no reaction to SIGINT within {deadline + 5.0} s")
        elapsed = time.monotonic() - t0
    finally:
        if p.poll() is None:
            p.kill()
    assert "INTERRUPTED Interrupted" in out, f"child did not raise myoscale.Interrupted:\n{out}\n{err}"
    assert elapsed < deadline, f"stopped {elapsed:.2f} s after SIGINT (deadline {deadline} s)"
    if need_result:
        assert "INTERRUPTED Interrupted result" in out, f"Interrupted carries no result:\n{out}"
    return out
