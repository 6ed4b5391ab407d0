"""myoscale benchmark harness: `python -m bench [--quick] [names...]`.

Each module bench/bench_<topic>.py defines ``BENCHMARKS``, a dict mapping a
benchmark name to a function ``f(quick: bool) -> dict`` returning
``{"figures": {...}, "ratios": {...}, "notes": "..."}``. Ratios compare the
C++ core against a reference measured in the same run (a NumPy/SciPy
implementation of the same algorithm, or a hardware bound); > 1 means the
core is faster. No targets are asserted: the harness reports.
"""
