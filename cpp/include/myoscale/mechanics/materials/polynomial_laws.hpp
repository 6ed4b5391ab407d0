// Isotropic polynomial laws of SPEC.md §6.3 (a)–(c), all decoupled (§6.2):
//   (a) reduced polynomial / Yeoh  W̄ = C10(Ī1−3) + C20(Ī1−3)² + C30(Ī1−3)³
//       (tendon, Table 3-2; connective tissue, Table 6-1 and eq 6.7; §5.3 rubber)
//   (b) Mooney–Rivlin              W̄ = C10(Ī1−3) + C01(Ī2−3)          (§5.3.3 beam)
//   (c) quadratic muscle matrix    W̄ = Σ_{1≤i+j≤2} Cij (Ī1−3)^i (Ī2−3)^j   (eq 3.54)
// Small-strain shear modulus μ = 2(C10 + C01), which must be > 0 (C01 may be
// negative, as in the muscle set).
#pragma once

#include "myoscale/mechanics/materials/decoupled.hpp"
#include "myoscale/mechanics/materials/law_spec.hpp"

namespace myoscale::mechanics {

/// Coefficients of W̄ = Σ Cij x^i y^j with x = Ī1 − 3, y = Ī2 − 3 (i + j <= 3).
struct PolynomialCoefficients {
    double C10 = 0, C01 = 0, C20 = 0, C11 = 0, C02 = 0, C30 = 0;
};

/// W̄ and its (Ī1, Ī2) derivatives for a polynomial in (Ī1 − 3, Ī2 − 3).
IsochoricEnergy polynomial_energy(const PolynomialCoefficients& c, double Ib1, double Ib2);

/// §6.3(a) reduced polynomial (Yeoh) law.
class ReducedPolynomial : public DecoupledMaterial {
public:
    struct Parameters {
        double C10, C20, C30, K;
    };
    explicit ReducedPolynomial(const Parameters& p);
    static LawSpec spec();
    std::string law() const override { return "reduced_polynomial"; }
    ParameterValues parameters() const override;
    double shear_modulus() const override { return 2.0 * p_.C10; }
    IsochoricEnergy isochoric(const Kinematics& k, double alpha) const override;

private:
    Parameters p_;
};

/// §6.3(b) Mooney–Rivlin law.
class MooneyRivlin : public DecoupledMaterial {
public:
    struct Parameters {
        double C10, C01, K;
    };
    explicit MooneyRivlin(const Parameters& p);
    static LawSpec spec();
    std::string law() const override { return "mooney_rivlin"; }
    ParameterValues parameters() const override;
    double shear_modulus() const override { return 2.0 * (p_.C10 + p_.C01); }
    IsochoricEnergy isochoric(const Kinematics& k, double alpha) const override;

private:
    Parameters p_;
};

/// Matrix coefficients of eq 3.54 (shared by the passive and the active muscle law).
struct MuscleMatrixCoefficients {
    double C10, C01, C20, C11, C02;
};

/// §6.3(c) quadratic muscle matrix (passive muscle, isotropic).
class MuscleMatrix : public DecoupledMaterial {
public:
    struct Parameters {
        MuscleMatrixCoefficients c;
        double K;
    };
    explicit MuscleMatrix(const Parameters& p);
    static LawSpec spec();
    std::string law() const override { return "muscle_matrix"; }
    ParameterValues parameters() const override;
    double shear_modulus() const override { return 2.0 * (p_.c.C10 + p_.c.C01); }
    IsochoricEnergy isochoric(const Kinematics& k, double alpha) const override;

private:
    Parameters p_;
};

}  // namespace myoscale::mechanics
