"""Sparse linear solvers behind one interface (SPEC.md §8: the Newton step K^ν Δu = −R^ν).

The numerics are in C++ (``cpp/include/myoscale/mechanics/linear_solvers.hpp``):

* ``"cholmod"`` -- CHOLMOD supernodal LL^T, for symmetric positive definite tangents;
* ``"ldlt"``    -- CHOLMOD simplicial LDL^T without pivoting (symmetric, possibly indefinite);
* ``"umfpack"`` -- UMFPACK LU with partial pivoting (any square matrix);
* ``"krylov"``  -- preconditioned CG / BiCGSTAB / GMRES (ILUT, incomplete Cholesky, Jacobi);
* ``"auto"``    -- symmetric A: LL^T, falling back to UMFPACK when A is not positive definite
  (active-fibre tangents; ``indefinite_fallback="ldlt"`` tries LDL^T first, then UMFPACK on a
  zero/tiny LDL^T pivot or a solution that fails the backward-error check); non-symmetric A:
  UMFPACK; Krylov when a direct factor would
  exceed ``max_factor_nnz`` or memory runs out. ``info.backend`` and ``info.fallbacks`` say
  what happened.

Matrices are given in full (both triangles) as any ``scipy.sparse`` matrix or a dense 2D
array; they cross into C++ as CSR (indptr, indices, data). The symmetric backends read the
lower triangle only. The symbolic analysis is reused while the sparsity pattern stays the
same, so a Newton loop calls ``factorize`` every iteration at the cost of the numeric
factorization alone.

Errors: :class:`myoscale.InputError` for non-square, non-finite or mismatched input;
:class:`myoscale.SolverError` for singular matrices (the message points at free rigid-body
modes), Krylov non-convergence (with the achieved residual) and unreliable solutions.
"""
from __future__ import annotations

from dataclasses import dataclass, fields
from typing import Optional

import numpy as np
import scipy.sparse as sps

from .. import _core
from .. import _validate as v
from ..errors import InputError

KINDS = ("auto", "cholmod", "ldlt", "umfpack", "krylov")

#: Tuning of the backends, the bound C++ struct ``LinearSolverOptions``
#: (dimensionless; defaults chosen for SPEC.md §8 Newton tangents). Keyword
#: construction with strict types (an unknown or mistyped field is an
#: InputError naming it); ranges are checked in C++ when a solver is made.
#:
#: symmetry: "detect" (|A - A^T| <= symmetry_tol max|A|), "symmetric" (trust the caller) or
#:     "general" (never use the symmetric backends in "auto").
#: pivot_tol: a pivot below pivot_tol times the largest entry of its column counts as zero.
#: backward_error_tol: a direct solution is accepted when
#:     ||b - A x||_inf / (||A||_inf ||x||_inf + ||b||_inf) is below it, after at most
#:     refinement_steps steps of iterative refinement; otherwise "auto" falls back.
#: max_factor_nnz: "auto" uses Krylov when a direct factor is predicted to hold more
#:     nonzeros (0: no limit).
#: sticky_fallback: "auto" starts later factorizations at the backend that worked last.
#: indefinite_fallback: "umfpack" (default) or "ldlt" (CHOLMOD simplicial LDL^T, then UMFPACK).
#: ordering: "default", "amd", "metis" or "nesdis" (CHOLMOD only).
#: apply_precision: "double" or "single" (apply_factor, GMRES's preconditioner in method newton_krylov:
#:     a float32 copy of the supernodal LL^T factor; solve() stays double).
#: krylov_method: "cg" (SPD only), "bicgstab" or "gmres"; preconditioner: "ilut", "ic",
#:     "jacobi" or "none"; tol; max_iterations; gmres_restart; ilut_drop_tol, ilut_fill_factor.
SolverOptions = _core.LinearSolverOptions


@dataclass(frozen=True)
class SolverInfo:
    """What the solver did last (see linear_solvers.hpp, LinearSolverInfo)."""

    kind: str
    backend: str
    ordering: str
    n: int
    nnz: int
    symmetric: bool
    factor_nnz: float
    factor_memory_bytes: float
    factor_flops: float
    analyses: int
    factorizations: int
    solves: int
    fallbacks: int
    total_fallbacks: int
    fallback_reason: str
    min_pivot_ratio: float
    min_pivot_index: int
    iterations: int
    residual: float
    backward_error: float
    analyze_seconds: float
    factorize_seconds: float
    solve_seconds: float


def _as_csr(A, name: str = "A") -> sps.csr_matrix:
    """A square, finite, real CSR matrix in canonical form (sorted indices, no duplicates)."""
    if sps.issparse(A):
        M = sps.csr_matrix(A)
    else:
        a = np.asarray(A)
        if a.ndim != 2:
            raise InputError(f"{name} must be a 2D matrix (scipy.sparse or dense), got shape {a.shape}")
        M = sps.csr_matrix(a) if a.dtype.kind in "iufb" else None
        if M is None:
            raise InputError(f"{name} must be a real matrix, got dtype {a.dtype}")
    if M.dtype.kind not in "iuf":
        raise InputError(f"{name} must be a real matrix, got dtype {M.dtype}")
    if M.shape[0] != M.shape[1]:
        raise InputError(f"{name} must be square, got shape {M.shape}")
    if M.shape[0] < 1:
        raise InputError(f"{name} must have at least one row, got shape {M.shape}")
    if M.dtype != np.float64:
        M = M.astype(np.float64)
    if not M.has_canonical_format:
        M = M.copy()
        M.sum_duplicates()
    if M.nnz and not np.all(np.isfinite(M.data)):
        k = int(np.flatnonzero(~np.isfinite(M.data))[0])
        row = int(np.searchsorted(M.indptr, k, side="right") - 1)
        raise InputError(f"{name} has a non-finite entry at (row {row}, column {int(M.indices[k])}): {M.data[k]}")
    return M


class LinearSolver:
    """A sparse solver of one kind; reuse it across Newton iterations (same pattern: no re-analysis).

    >>> s = make_solver("auto")
    >>> x = s.factorize(K).solve(-R)
    >>> s.info.backend, s.info.fallbacks
    """

    def __init__(self, kind: str = "auto", options: Optional[SolverOptions] = None):
        self.kind = v.choice("kind", kind, KINDS)
        if options is not None and not isinstance(options, SolverOptions):
            raise InputError(f"options must be a SolverOptions, got {type(options).__name__}")
        self.options = options.copy() if options is not None else SolverOptions()
        self._impl = _core.LinearSolver(kind=self.kind, options=self.options)  # validates the options
        self.n: Optional[int] = None

    def analyze(self, A) -> "LinearSolver":
        """Symbolic analysis of A's sparsity pattern (optional: factorize does it when needed)."""
        M = _as_csr(A)
        self._impl.analyze(n_rows=M.shape[0], n_cols=M.shape[1], indptr=M.indptr, indices=M.indices, data=M.data)
        return self

    def factorize(self, A) -> "LinearSolver":
        """Numeric factorization of A (full matrix, both triangles); returns self."""
        M = _as_csr(A)
        try:
            self._impl.factorize(n_rows=M.shape[0], n_cols=M.shape[1], indptr=M.indptr, indices=M.indices,
                                 data=M.data)
        except BaseException:
            self.n = None
            raise
        self.n = M.shape[0]  # (the C++ object serializes calls from several threads)
        return self

    def solve(self, b) -> np.ndarray:
        """x = A^{-1} b; b is 1D (n,) or 2D (n, k) with one right-hand side per column."""
        if self.n is None:
            raise InputError("solve() needs a successful factorize(A) first")
        a = np.asarray(b)
        if a.ndim == 1:
            rhs = v.array("b", a, shape=(self.n,))
        elif a.ndim == 2:
            rhs = v.array("b", a, ndim=2)
            if rhs.shape[0] != self.n or rhs.shape[1] < 1:
                raise InputError(f"b must have shape ({self.n}, k) with k >= 1 (one row per unknown), got {rhs.shape}")
        else:
            raise InputError(f"b must be 1D (n,) or 2D (n, k), got shape {a.shape}")
        return self._impl.solve(b=rhs)

    def set_iterative_tolerance(self, tol: float) -> "LinearSolver":
        """Relative-residual target of a Krylov backend for the next solves (Newton's forcing
        term), in [options.tol, 1); direct backends ignore it."""
        self._impl.set_iterative_tolerance(tol=v.finite("tol", tol))  # range checked in C++
        return self

    @property
    def iterative(self) -> bool:
        """True when the current factorization is a Krylov one."""
        return bool(self._impl.iterative)

    @property
    def info(self) -> SolverInfo:
        d = self._impl.info()
        return SolverInfo(**{f.name: d[f.name] for f in fields(SolverInfo)})

    def __repr__(self) -> str:
        return f"LinearSolver(kind={self.kind!r}, backend={self.info.backend!r})"


def make_solver(kind: str = "auto", **opts) -> LinearSolver:
    """A solver of the given kind ("auto", "cholmod", "ldlt", "umfpack", "krylov");
    keyword options are the fields of :class:`SolverOptions` (``SolverOptions.field_names``)."""
    return LinearSolver(kind, SolverOptions(**opts))


def solve(A, b, kind: str = "auto", **opts) -> np.ndarray:
    """One-shot x = A^{-1} b (factorize + solve); see :func:`make_solver` for the options."""
    return make_solver(kind, **opts).factorize(A).solve(b)


__all__ = ["KINDS", "LinearSolver", "SolverInfo", "SolverOptions", "make_solver", "solve"]
