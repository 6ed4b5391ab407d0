// SPEC.md §6.3(c): quadratic muscle matrix W̄ = Σ_{1≤i+j≤2} Cij (Ī1−3)^i (Ī2−3)^j (eq 3.54),
// passive isotropic muscle. μ = 2(C10 + C01) > 0 (C01 may be negative, as in Tables 3-1/6-2).
#pragma once

#include <string>

#include "myoscale/mechanics/materials/decoupled.hpp"
#include "myoscale/mechanics/materials/law_spec.hpp"
#include "myoscale/mechanics/materials/polynomial.hpp"

namespace myoscale::mechanics {

/// Declare the matrix coefficients C10..C02 of a law whose parameter struct P
/// derives from MuscleMatrixCoefficients (the passive and the active muscle).
template <class P>
void add_muscle_matrix_parameters(StructTable<P>& t, const std::string& required_by) {
    const char* st = stress_unit();
    const std::string src = "SPEC.md 6.3(c)";
    t.add_required(&P::C10, "C10", st, "matrix (I1b-3) coefficient", src, any_finite(), required_by)
        .add_required(&P::C01, "C01", st, "matrix (I2b-3) coefficient (mu = 2(C10 + C01) > 0)", src, any_finite(),
                      required_by)
        .add(&P::C20, "C20", st, "matrix (I1b-3)^2 coefficient", src)
        .add(&P::C11, "C11", st, "matrix (I1b-3)(I2b-3) coefficient", src)
        .add(&P::C02, "C02", st, "matrix (I2b-3)^2 coefficient", src);
}

/// The matrix coefficients of Tables 3-1 and 6-2 (SPEC.md §6.3(c)) with bulk modulus K.
ParameterValues muscle_matrix_table_values(double K);

/// §6.3(c) quadratic muscle matrix (passive muscle, isotropic).
class MuscleMatrix : public DecoupledMaterial {
public:
    struct Parameters : MuscleMatrixCoefficients {
        double K;  // required
    };
    static constexpr bool kUsesFibre = false, kUsesActivation = false;
    static const StructTable<Parameters>& parameter_table();

    explicit MuscleMatrix(const Parameters& p);
    std::string law() const override { return parameter_table().model(); }
    ParameterValues parameters() const override { return parameter_table().to_values(p_); }
    double shear_modulus() const override { return 2.0 * (p_.C10 + p_.C01); }
    IsochoricEnergy isochoric(const Kinematics& k, double alpha) const override;

private:
    Parameters p_;
};

}  // namespace myoscale::mechanics
