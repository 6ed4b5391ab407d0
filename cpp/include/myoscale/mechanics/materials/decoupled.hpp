// Decoupled invariant laws W = W̄(Ī1, Ī2, Ī4) + (K/2)(J − 1)² (SPEC.md §6.2).
//
// A law only supplies W̄ and its first and second derivatives with respect to
// the isochoric invariants; S, P, σ and the tangent follow from the §6.2
// formulas, evaluated once here for all of them. The material tangent
//   ℂ = 4 Σ W̄_ab ∂Ī_a/∂C ⊗ ∂Ī_b/∂C + 4 Σ W̄_a ∂²Ī_a/∂C∂C + J p̃ C⁻¹⊗C⁻¹ − 2Jp C⁻¹⊙C⁻¹
// is a combination of X⊗Y over the basis X, Y ∈ {I, C, C⁻¹, N⊗N} plus
// C⁻¹⊙C⁻¹ and I⊙I; it is collected as a 4x4 coefficient matrix and pushed
// forward term by term (kinematics.hpp), which gives A = dP/dF of eq 5.20.
#pragma once

#include "myoscale/mechanics/materials/material.hpp"

namespace myoscale::mechanics {

/// W̄ and its derivatives; index 0 = Ī1, 1 = Ī2, 2 = Ī4.
struct IsochoricEnergy {
    double W = 0.0;
    double d[3] = {0.0, 0.0, 0.0};
    double dd[3][3] = {{0.0, 0.0, 0.0}, {0.0, 0.0, 0.0}, {0.0, 0.0, 0.0}};
};

class DecoupledMaterial : public Material {
public:
    double bulk_modulus() const override { return K_; }
    void evaluate_kinematics(const Kinematics& k, double alpha, MaterialResponse& out, bool tangent) const final;

    /// W̄ and its invariant derivatives at the point (the law's whole job).
    virtual IsochoricEnergy isochoric(const Kinematics& k, double alpha) const = 0;

protected:
    /// K >= 0 (0 only for parts of a composite law; registry laws require K > 0).
    explicit DecoupledMaterial(double K) : K_(K) {}
    double K_;
};

/// Throw InputError unless the small-strain shear modulus of `law` is finite and > 0.
void require_positive_shear_modulus(const std::string& law, const std::string& formula, double mu);

}  // namespace myoscale::mechanics
