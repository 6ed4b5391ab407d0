// Thomas solve and factored constant tridiagonal matrices (core/tridiagonal.hpp).
#include "myoscale/core/tridiagonal.hpp"

#include <cmath>
#include <string>

#include "myoscale/core/errors.hpp"
#include "myoscale/core/validate.hpp"

namespace myoscale {

namespace {

[[noreturn]] void throw_bad_pivot(double pivot, Index i) {
    const std::string where = " pivot (" + format_number(pivot) + ") at row " + std::to_string(i) +
                              " of a tridiagonal solve; the matrix is not diagonally dominant";
    if (pivot == 0.0) throw SolverError("zero" + where);
    throw NumericalError("non-finite" + where);
}

inline void check_pivot(double pivot, Index i) {
    if (!(std::isfinite(pivot) && pivot != 0.0)) throw_bad_pivot(pivot, i);
}

void check_size(Index n) {
    if (n < 1) throw InputError("tridiagonal solve: system size must be >= 1, got " + std::to_string(n));
}

// The textbook sweep, for the smallest systems.
void thomas_one_sided(Index n, const double* sub, const double* diag, const double* sup, const double* rhs,
                      double* x, double* work) {
    check_pivot(diag[0], 0);
    work[0] = n > 1 ? sup[0] / diag[0] : 0.0;
    x[0] = rhs[0] / diag[0];
    for (Index i = 1; i < n; ++i) {
        const double denom = diag[i] - sub[i] * work[i - 1];
        check_pivot(denom, i);
        work[i] = i + 1 < n ? sup[i] / denom : 0.0;
        x[i] = (rhs[i] - sub[i] * x[i - 1]) / denom;  // reads rhs[i] before writing x[i]: aliasing is safe
    }
    for (Index i = n - 2; i >= 0; --i) x[i] -= work[i] * x[i + 1];
}

}  // namespace

void thomas_solve(Index n, const double* sub, const double* diag, const double* sup, const double* rhs, double* x,
                  double* work) {
    check_size(n);
    if (n < 4) return thomas_one_sided(n, sub, diag, sup, rhs, x, work);
    //   top rows i < p:     x_i = g_i - w_i x_{i+1}   (g in x, w in work)
    //   bottom rows i > p:  x_i = h_i - u_i x_{i-1}   (h in x, u in work)
    const Index p = n / 2, last = n - 1, n_bottom = n - 1 - p;  // n_bottom <= p
    check_pivot(diag[0], 0);
    check_pivot(diag[last], last);
    work[0] = sup[0] / diag[0];
    x[0] = rhs[0] / diag[0];
    work[last] = sub[last] / diag[last];
    x[last] = rhs[last] / diag[last];
    for (Index t = 1; t < p; ++t) {
        const double den = diag[t] - sub[t] * work[t - 1];
        check_pivot(den, t);
        work[t] = sup[t] / den;
        x[t] = (rhs[t] - sub[t] * x[t - 1]) / den;
        if (t < n_bottom) {
            const Index j = last - t;
            const double den2 = diag[j] - sup[j] * work[j + 1];
            check_pivot(den2, j);
            work[j] = sub[j] / den2;
            x[j] = (rhs[j] - sup[j] * x[j + 1]) / den2;
        }
    }
    const double den = diag[p] - sub[p] * work[p - 1] - sup[p] * work[p + 1];
    check_pivot(den, p);
    x[p] = (rhs[p] - sub[p] * x[p - 1] - sup[p] * x[p + 1]) / den;
    for (Index t = 1; t <= p; ++t) {
        x[p - t] -= work[p - t] * x[p - t + 1];
        if (t <= n_bottom) x[p + t] -= work[p + t] * x[p + t - 1];
    }
}

TridiagonalFactor::TridiagonalFactor(Index n, const double* sub, const double* diag, const double* sup)
    : n_(n), sub_(sub, sub + (n > 0 ? n : 0)), mult_(n > 0 ? n : 0), inv_pivot_(n > 0 ? n : 0) {
    check_size(n);
    // The one-sided elimination, keeping the pivots' inverses: each solve is
    // then two multiply-add sweeps. (The twisted order of thomas_solve buys
    // latency for the divisions, which the factored solve no longer has.)
    double den = diag[0];
    check_pivot(den, 0);
    inv_pivot_[0] = 1.0 / den;
    mult_[0] = n > 1 ? sup[0] / den : 0.0;
    for (Index i = 1; i < n; ++i) {
        den = diag[i] - sub[i] * mult_[i - 1];
        check_pivot(den, i);
        inv_pivot_[i] = 1.0 / den;
        mult_[i] = i + 1 < n ? sup[i] / den : 0.0;
    }
}

void TridiagonalFactor::solve(double* x) const {
    const Index n = n_;
    if (n < 1) return;
    const double *inv = inv_pivot_.data(), *w = mult_.data(), *sub = sub_.data();
    x[0] *= inv[0];
    for (Index i = 1; i < n; ++i) x[i] = (x[i] - sub[i] * x[i - 1]) * inv[i];
    for (Index i = n - 2; i >= 0; --i) x[i] -= w[i] * x[i + 1];
}

}  // namespace myoscale
