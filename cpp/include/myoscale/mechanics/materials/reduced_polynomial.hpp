// SPEC.md §6.3(a): reduced polynomial / Yeoh law W̄ = C10(Ī1−3) + C20(Ī1−3)² + C30(Ī1−3)³
// (tendon, Table 3-2; connective tissue, Table 6-1 and eq 6.7; §5.3 rubber). μ = 2 C10 > 0.
#pragma once

#include "myoscale/mechanics/materials/decoupled.hpp"
#include "myoscale/mechanics/materials/law_spec.hpp"
#include "myoscale/mechanics/materials/polynomial.hpp"

namespace myoscale::mechanics {

/// §6.3(a) reduced polynomial (Yeoh) law.
class ReducedPolynomial : public DecoupledMaterial {
public:
    struct Parameters {
        double C10;  // required
        double C20 = 0.0, C30 = 0.0;
        double K;  // required
    };
    static constexpr bool kUsesFibre = false, kUsesActivation = false;
    /// The one declaration of the parameters and of the named sets (tendon, CT, rubber).
    static const StructTable<Parameters>& parameter_table();

    explicit ReducedPolynomial(const Parameters& p);
    std::string law() const override { return parameter_table().model(); }
    ParameterValues parameters() const override { return parameter_table().to_values(p_); }
    double shear_modulus() const override { return 2.0 * p_.C10; }
    IsochoricEnergy isochoric(const Kinematics& k, double alpha) const override;

private:
    Parameters p_;
};

}  // namespace myoscale::mechanics
