// Polynomial isochoric energies in (Ī1 − 3, Ī2 − 3), shared by the isotropic
// laws of SPEC.md §6.3 (a)–(c), the matrix of the active muscle (d) and the
// asymmetric CT (e). Small-strain shear modulus μ = 2(C10 + C01).
#pragma once

#include "myoscale/mechanics/materials/decoupled.hpp"

namespace myoscale::mechanics {

/// Coefficients of W̄ = Σ Cij x^i y^j with x = Ī1 − 3, y = Ī2 − 3 (i + j <= 3).
struct PolynomialCoefficients {
    double C10 = 0, C01 = 0, C20 = 0, C11 = 0, C02 = 0, C30 = 0;
};

/// W̄ and its (Ī1, Ī2) derivatives for a polynomial in (Ī1 − 3, Ī2 − 3).
IsochoricEnergy polynomial_energy(const PolynomialCoefficients& c, double Ib1, double Ib2);

/// Matrix coefficients of eq 3.54 (shared by the passive and the active muscle law).
struct MuscleMatrixCoefficients {
    double C10, C01;  // required
    double C20 = 0.0, C11 = 0.0, C02 = 0.0;
};

/// The polynomial of the matrix coefficients.
PolynomialCoefficients polynomial_of(const MuscleMatrixCoefficients& m);

}  // namespace myoscale::mechanics
