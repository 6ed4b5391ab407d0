// Tension/compression-asymmetric connective tissue, SPEC.md §6.3(e), eq 6.8:
//   W = W1 + H(I4 − 1) W2,
// both of the eq 6.7 form A10(Ī1−3) + A20(Ī1−3)² + A30(Ī1−3)³; the volumetric
// term (K/2)(J−1)² belongs to W1 (W2 has K = 0). I4 = N·CN is the NON-reduced
// invariant and H(0) = 0, evaluated at the current iterate: stress and tangent
// jump where I4 crosses 1 (H contributes no derivative).
// Small-strain shear modulus (H(0) = 0): 2 A10_1, which must be > 0; in fibre
// tension the shear modulus is 2(A10_1 + A10_2), also required > 0.
#pragma once

#include "myoscale/mechanics/materials/decoupled.hpp"
#include "myoscale/mechanics/materials/law_spec.hpp"

namespace myoscale::mechanics {

class AsymmetricConnectiveTissue : public DecoupledMaterial {
public:
    struct Parameters {
        double A10_1, A20_1 = 0.0, A30_1 = 0.0;  ///< W1 (always on); A10_1 required
        double A10_2, A20_2 = 0.0, A30_2 = 0.0;  ///< W2 (on in fibre tension, I4 > 1); A10_2 required
        double K;                                ///< required
    };
    static constexpr bool kUsesFibre = true, kUsesActivation = false;
    static const StructTable<Parameters>& parameter_table();

    explicit AsymmetricConnectiveTissue(const Parameters& p);
    std::string law() const override { return parameter_table().model(); }
    ParameterValues parameters() const override { return parameter_table().to_values(p_); }
    bool uses_fibre() const override { return kUsesFibre; }
    double shear_modulus() const override { return 2.0 * p_.A10_1; }
    IsochoricEnergy isochoric(const Kinematics& k, double alpha) const override;

private:
    Parameters p_;
};

}  // namespace myoscale::mechanics
