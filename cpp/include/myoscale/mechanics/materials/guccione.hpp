// Guccione transversely isotropic law, SPEC.md §6.3(f) (not decoupled; own formula):
//   W = (C_g/2)(e^Q − 1) + (K/2)(J − 1)²,  E = ½(C − I) (non-isochoric),
//   Q = b_f E_ff² + b_t (E_ss² + E_nn² + E_sn² + E_ns²) + b_fs (E_fs² + E_sf² + E_fn² + E_nf²)
// in the material frame (f, s, n), f = N. Because b_t weights the transverse
// block isotropically, Q and S do not depend on the choice of s, n, and can be
// written without building the frame (f = N, E_ff = f·Ef):
//   Q = b_t E:E + 2(b_fs − b_t)|Ef|² + (b_f − 2b_fs + b_t) E_ff²,
//   S = C_g e^Q G + J K (J − 1) C⁻¹,
//   G = 𝔹∘E = b_t E + (b_fs − b_t)(f⊗Ef + Ef⊗f) + (b_f − 2b_fs + b_t) E_ff f⊗f,
//   ℂ = ∂S/∂E = C_g e^Q [2 G⊗G + b_t I⊙I + (b_fs − b_t)(M⊙I + I⊙M) + (b_f − 2b_fs + b_t) M⊗M]
//       + J p̃ C⁻¹⊗C⁻¹ − 2Jp C⁻¹⊙C⁻¹,  M = f⊗f.
// (The frame form of §1.5 is checked against this one in the unit tests.)
// Units: N/cm²; the literature set (kPa) is stored converted, 1 kPa = 0.1 N/cm².
#pragma once

#include "myoscale/mechanics/materials/law_spec.hpp"
#include "myoscale/mechanics/materials/material.hpp"

namespace myoscale::mechanics {

class Guccione : public Material {
public:
    /// Defaults: the benchmark set of SPEC.md §6.3(f), converted from kPa (1 kPa = 0.1 N/cm²).
    struct Parameters {
        double C_g = 2.0 * 0.1;  ///< N/cm², 2 kPa
        double b_f = 8.0, b_t = 2.0, b_fs = 4.0;
        double K = 1.0e3 * 0.1;  ///< N/cm², 10^3 kPa
    };
    static constexpr bool kUsesFibre = true, kUsesActivation = false;
    static const StructTable<Parameters>& parameter_table();

    explicit Guccione(const Parameters& p);
    std::string law() const override { return parameter_table().model(); }
    ParameterValues parameters() const override { return parameter_table().to_values(p_); }
    bool uses_fibre() const override { return kUsesFibre; }
    /// Largest small-strain shear modulus, (C_g/2) max(b_fs, b_t).
    double shear_modulus() const override;
    double bulk_modulus() const override { return p_.K; }
    void evaluate_kinematics(const Kinematics& k, double alpha, MaterialResponse& out, bool tangent) const override;

    /// Q at Green–Lagrange strain E for fibre f, frame-free form (for tests and the energy).
    double exponent_Q(const Mat3& E, const Vec3& f) const;

private:
    Parameters p_;
};

}  // namespace myoscale::mechanics
