"""Reliability of the RVE layer (issues #10, #20): Ctrl-C stops a long homogenisation.

The RVE is small (12 x 12 x 4 nodes: each factorization is short, so the poll between Newton
iterations comes soon) and the call long (10^5 load steps)."""
from _interrupt import check_interrupts


def test_interrupt_stops_a_long_rve_response():
    check_interrupts("""
    from myoscale import rve
    r = rve.RVE.honeycomb(12, 4, "medium", ct="ct_eq67", fibre="muscle_matrix_sec6_3", load_steps=10**5)
    r.response(rve.F0_TEST)
    """, start_delay=2.0)
