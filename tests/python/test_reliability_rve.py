"""Reliability of the RVE layer (issues #10, #20): Ctrl-C stops a long homogenisation."""
from _interrupt import check_interrupts


def test_interrupt_stops_a_long_rve_response():
    check_interrupts("""
    from myoscale import rve
    r = rve.RVE.honeycomb(24, 8, "medium", ct="ct_eq67", fibre="muscle_matrix_sec6_3", load_steps=200)
    r.response(rve.F0_TEST)
    """, start_delay=3.0)
