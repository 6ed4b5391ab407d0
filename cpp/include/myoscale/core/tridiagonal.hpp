// The one tridiagonal (Thomas) solver of the package (issue #11): a solve of
// a general tridiagonal system, and the factors of a constant matrix reused
// for many right-hand sides. No pivoting: for the diagonally dominant
// matrices of the cable schemes (SPEC.md §1.2, §1.3).
//
// Row i reads  sub[i] x[i-1] + diag[i] x[i] + sup[i] x[i+1] = rhs[i]
// (sub[0] and sup[n-1] are not used). From n = 4 on, thomas_solve's
// elimination is twisted: one sweep down from row 0 and one up from row n-1
// meet at the middle row n/2. The two recurrences are independent, so interleaving them
// halves the division-latency chain that bounds the one-sided sweep; the
// operation count is the same. Below n = 4 the textbook sweep is used.
#pragma once

#include <vector>

#include "myoscale/core/types.hpp"

namespace myoscale {

/// Solve the tridiagonal system of size n >= 1 (InputError otherwise) into x;
/// x may alias rhs; `work` holds n doubles. SolverError on a zero pivot,
/// NumericalError on a non-finite one (naming the row).
void thomas_solve(Index n, const double* sub, const double* diag, const double* sup, const double* rhs, double* x,
                  double* work);

/// The elimination of a constant tridiagonal matrix, done once (one-sided,
/// from row 0): each solve is then the two substitution sweeps, with the
/// pivots' inverses (no divisions).
class TridiagonalFactor {
public:
    TridiagonalFactor() = default;
    /// Factor the matrix (same conventions and errors as thomas_solve).
    TridiagonalFactor(Index n, const double* sub, const double* diag, const double* sup);
    /// Overwrite rhs (size()) with the solution.
    void solve(double* rhs) const;
    Index size() const { return n_; }

private:
    Index n_ = 0;
    std::vector<double> sub_;        ///< the matrix's sub-diagonal
    std::vector<double> mult_;       ///< eliminated super-diagonal sup/pivot
    std::vector<double> inv_pivot_;  ///< 1 / pivot of each row
};

}  // namespace myoscale
