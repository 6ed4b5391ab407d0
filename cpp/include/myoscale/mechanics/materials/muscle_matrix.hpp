// SPEC.md §6.3(c): quadratic muscle matrix W̄ = Σ_{1≤i+j≤2} Cij (Ī1−3)^i (Ī2−3)^j (eq 3.54),
// passive isotropic muscle. μ = 2(C10 + C01) > 0 (C01 may be negative, as in Tables 3-1/6-2).
#pragma once

#include "myoscale/mechanics/materials/decoupled.hpp"
#include "myoscale/mechanics/materials/law_spec.hpp"
#include "myoscale/mechanics/materials/polynomial.hpp"

namespace myoscale::mechanics {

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
