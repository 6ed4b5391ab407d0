// SPEC.md §6.3(b): Mooney–Rivlin law W̄ = C10(Ī1−3) + C01(Ī2−3) (§5.3.3 beam). μ = 2(C10 + C01) > 0.
#pragma once

#include "myoscale/mechanics/materials/decoupled.hpp"
#include "myoscale/mechanics/materials/law_spec.hpp"
#include "myoscale/mechanics/materials/polynomial.hpp"

namespace myoscale::mechanics {

/// §6.3(b) Mooney–Rivlin law.
class MooneyRivlin : public DecoupledMaterial {
public:
    struct Parameters {
        double C10, C01, K;  // all required
    };
    static constexpr bool kUsesFibre = false, kUsesActivation = false;
    static const StructTable<Parameters>& parameter_table();

    explicit MooneyRivlin(const Parameters& p);
    std::string law() const override { return parameter_table().model(); }
    ParameterValues parameters() const override { return parameter_table().to_values(p_); }
    double shear_modulus() const override { return 2.0 * (p_.C10 + p_.C01); }
    IsochoricEnergy isochoric(const Kinematics& k, double alpha) const override;

private:
    Parameters p_;
};

}  // namespace myoscale::mechanics
