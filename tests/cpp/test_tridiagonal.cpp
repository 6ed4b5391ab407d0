// The one tridiagonal solver (core/tridiagonal.hpp).
#include <catch2/catch.hpp>

#include <cmath>
#include <random>
#include <vector>

#include <Eigen/Dense>

#include "myoscale/core/errors.hpp"
#include "myoscale/core/tridiagonal.hpp"

using namespace myoscale;

TEST_CASE("thomas_solve and TridiagonalFactor agree with a dense LU solve", "[core][tridiagonal]") {
    std::mt19937 gen(7);
    std::uniform_real_distribution<double> u(-1.0, 1.0);
    for (Index n : {1, 2, 3, 4, 5, 6, 7, 50, 51}) {  // one-sided below 4, twisted (even and odd) above
        VectorXd sub(n), diag(n), sup(n), rhs(n), x(n), work(n);
        MatrixXd A = MatrixXd::Zero(n, n);
        for (Index i = 0; i < n; ++i) {
            sub[i] = u(gen);
            sup[i] = u(gen);
            diag[i] = 2.5 + u(gen);
            rhs[i] = u(gen);
            A(i, i) = diag[i];
            if (i > 0) A(i, i - 1) = sub[i];
            if (i + 1 < n) A(i, i + 1) = sup[i];
        }
        const VectorXd ref = A.partialPivLu().solve(rhs);
        thomas_solve(n, sub.data(), diag.data(), sup.data(), rhs.data(), x.data(), work.data());
        CHECK((x - ref).cwiseAbs().maxCoeff() < 1e-13);
        VectorXd y = rhs;
        TridiagonalFactor(n, sub.data(), diag.data(), sup.data()).solve(y.data());
        CHECK((y - ref).cwiseAbs().maxCoeff() < 1e-13);
        thomas_solve(n, sub.data(), diag.data(), sup.data(), rhs.data(), rhs.data(), work.data());  // in place
        CHECK((rhs - ref).cwiseAbs().maxCoeff() < 1e-13);
    }
    std::vector<double> z = {0.0, 1.0}, o = {1.0, 1.0}, x(2), w(2);
    CHECK_THROWS_AS(thomas_solve(2, o.data(), z.data(), o.data(), o.data(), x.data(), w.data()), SolverError);
    CHECK_THROWS_AS(TridiagonalFactor(2, o.data(), z.data(), o.data()), SolverError);
    std::vector<double> nan2 = {NAN, 1.0};
    CHECK_THROWS_AS(thomas_solve(2, o.data(), nan2.data(), o.data(), o.data(), x.data(), w.data()), NumericalError);
    CHECK_THROWS_AS(thomas_solve(0, o.data(), o.data(), o.data(), o.data(), x.data(), w.data()), InputError);
    // A singular middle pivot in the twisted sweep: rows [1 1 0 0; 1 2 1 0; 0 1 2 1; 0 0 1 1] have
    // pivots 1, 1 from the top and 1, 1 from the bottom, leaving 2 - 1 - 1 = 0 in the middle row 2.
    std::vector<double> s4 = {0, 1, 1, 1}, d4 = {1, 2, 2, 1}, u4 = {1, 1, 1, 0}, r4(4, 1.0), x4(4), w4(4);
    CHECK_THROWS_AS(thomas_solve(4, s4.data(), d4.data(), u4.data(), r4.data(), x4.data(), w4.data()), SolverError);
    CHECK_THROWS_AS(TridiagonalFactor(4, s4.data(), d4.data(), u4.data()), SolverError);
}

