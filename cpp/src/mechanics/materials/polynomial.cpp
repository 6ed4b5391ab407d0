// Polynomial isochoric energies, SPEC.md §6.3 (a)–(e).
#include "myoscale/mechanics/materials/polynomial.hpp"

namespace myoscale::mechanics {

IsochoricEnergy polynomial_energy(const PolynomialCoefficients& c, double Ib1, double Ib2) {
    const double x = Ib1 - 3.0, y = Ib2 - 3.0;
    IsochoricEnergy w;
    w.W = c.C10 * x + c.C01 * y + c.C20 * x * x + c.C11 * x * y + c.C02 * y * y + c.C30 * x * x * x;
    w.d[0] = c.C10 + 2.0 * c.C20 * x + c.C11 * y + 3.0 * c.C30 * x * x;
    w.d[1] = c.C01 + c.C11 * x + 2.0 * c.C02 * y;
    w.dd[0][0] = 2.0 * c.C20 + 6.0 * c.C30 * x;
    w.dd[0][1] = w.dd[1][0] = c.C11;
    w.dd[1][1] = 2.0 * c.C02;
    return w;
}

PolynomialCoefficients polynomial_of(const MuscleMatrixCoefficients& m) {
    PolynomialCoefficients c;
    c.C10 = m.C10;
    c.C01 = m.C01;
    c.C20 = m.C20;
    c.C11 = m.C11;
    c.C02 = m.C02;
    return c;
}

}  // namespace myoscale::mechanics
