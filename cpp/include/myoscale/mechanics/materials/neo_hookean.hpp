// Compressible neo-Hookean law (a plain test material; not one of SPEC.md §6.3's tissues):
//   W = (μ/2)(I1 − 3) − μ ln J + (λ/2)(ln J)²,
//   S = μ (I − C⁻¹) + λ ln J C⁻¹,  P = F S,
//   ℂ = λ C⁻¹⊗C⁻¹ + 2(μ − λ ln J) C⁻¹⊙C⁻¹   (C⁻¹⊙C⁻¹ = −∂C⁻¹/∂C).
// Small-strain shear modulus μ, bulk modulus λ + 2μ/3 (Lamé constants, N/cm²).
#pragma once

#include "myoscale/mechanics/materials/law_spec.hpp"
#include "myoscale/mechanics/materials/material.hpp"

namespace myoscale::mechanics {

class NeoHookean : public Material {
public:
    struct Parameters {
        double mu, lambda;  // required
    };
    static constexpr bool kUsesFibre = false, kUsesActivation = false;
    static const StructTable<Parameters>& parameter_table();

    explicit NeoHookean(const Parameters& p) : p_(p) {}
    std::string law() const override { return parameter_table().model(); }
    ParameterValues parameters() const override { return parameter_table().to_values(p_); }
    double shear_modulus() const override { return p_.mu; }
    double bulk_modulus() const override { return p_.lambda + 2.0 * p_.mu / 3.0; }
    void evaluate_kinematics(const Kinematics& k, double alpha, MaterialResponse& out, bool tangent) const override;

private:
    Parameters p_;
};

}  // namespace myoscale::mechanics
