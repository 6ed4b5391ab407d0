"""Meshfree discretization: B-spline kernels, RK shape functions, SCNI (SPEC.md §7)."""
