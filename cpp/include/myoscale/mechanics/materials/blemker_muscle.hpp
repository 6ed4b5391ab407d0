// Transversely isotropic active muscle, SPEC.md §6.3(d) (eqs 3.53, 3.55–3.57):
//   W = W̄_iso(Ī1, Ī2) + W_fibre(λ̄) + (K/2)(J − 1)²,  λ̄ = √Ī4,
// with the quadratic matrix of §6.3(c) and the Blemker-type fibre term
//   λ̄ dW_fibre/dλ̄ = σ_fibre(λ̄) = σ_max f_total(λ*) λ*,  λ* = λ̄/λ_ofl,
//   f_total = α f_active + f_passive.
// Curves (SPEC.md §6.3(d)): f_active is piecewise quadratic on (0.4, 1.6), zero
// outside; f_passive is 0 for s ≤ 1, P1(e^{P2(s−1)} − 1) up to s_lin, and the C¹
// linear continuation P3 s + P4 beyond.
#pragma once

#include "myoscale/mechanics/materials/decoupled.hpp"
#include "myoscale/mechanics/materials/law_spec.hpp"
#include "myoscale/mechanics/materials/muscle_matrix.hpp"
#include "myoscale/mechanics/materials/polynomial.hpp"

namespace myoscale::mechanics {

/// Parameters of the fibre curves (SPEC.md §6.3(d)); these are THE defaults of the law.
struct BlemkerFibreParameters {
    double sigma_max = 30.0;  ///< N/cm², maximal isometric stress
    double lambda_ofl = 1.4;  ///< optimal fibre stretch
    double P1 = 0.05;         ///< passive-curve scale
    double P2 = 6.6;          ///< passive-curve exponent
    double s_lin = 1.4;       ///< start of the linear passive branch (normalised stretch) [A]
};

/// A curve value and its derivative.
struct CurveValue {
    double f, df;
};

CurveValue blemker_active_curve(double s);
CurveValue blemker_passive_curve(double s, const BlemkerFibreParameters& p);
/// ∫_0^s f_active and ∫_0^s f_passive (for the energy output).
double blemker_active_integral(double s);
double blemker_passive_integral(double s, const BlemkerFibreParameters& p);
/// σ_fibre(λ̄) = σ_max f_total(λ̄/λ_ofl) λ̄/λ_ofl (N/cm²).
double blemker_fibre_stress(double lambda_bar, double alpha, const BlemkerFibreParameters& p);

class BlemkerMuscle : public DecoupledMaterial {
public:
    struct Parameters : MuscleMatrixCoefficients, BlemkerFibreParameters {
        double K;  // required
    };
    static constexpr bool kUsesFibre = true, kUsesActivation = true;
    static const StructTable<Parameters>& parameter_table();

    explicit BlemkerMuscle(const Parameters& p);
    std::string law() const override { return parameter_table().model(); }
    ParameterValues parameters() const override { return parameter_table().to_values(p_); }
    bool uses_fibre() const override { return kUsesFibre; }
    bool uses_activation() const override { return kUsesActivation; }
    /// Matrix shear modulus 2(C10 + C01) (the fibre term adds none in shear at λ̄ = 1).
    double shear_modulus() const override { return 2.0 * (p_.C10 + p_.C01); }
    IsochoricEnergy isochoric(const Kinematics& k, double alpha) const override;

private:
    Parameters p_;
    double active_at_rest_ = 0.0, passive_at_rest_ = 0.0;  // curve integrals at λ* = 1/λ_ofl
};

}  // namespace myoscale::mechanics
