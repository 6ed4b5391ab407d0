// Guccione transversely isotropic law, SPEC.md §6.3(f).
#include "myoscale/mechanics/materials/guccione.hpp"

#include <algorithm>
#include <cmath>

namespace myoscale::mechanics {

const StructTable<Guccione::Parameters>& Guccione::parameter_table() {
    static const StructTable<Parameters> table = [] {
        const std::string src = "SPEC.md 6.3(f)";
        StructTable<Parameters> t("guccione",
                                  "Guccione: (C_g/2)(exp(Q) - 1) + (K/2)(J-1)^2, Q = b_f E_ff^2 + b_t(transverse) + "
                                  "b_fs(fibre-sheet shear); E non-isochoric",
                                  "SPEC.md 6.3(f) (defaults converted from kPa: 1 kPa = 0.1 N/cm^2)");
        t.add(&Parameters::C_g, "C_g", stress_unit(), "stiffness scale (2 kPa)", src, greater_than(0.0))
            .add(&Parameters::b_f, "b_f", "1", "fibre exponent", src, greater_than(0.0))
            .add(&Parameters::b_t, "b_t", "1", "transverse exponent", src, greater_than(0.0))
            .add(&Parameters::b_fs, "b_fs", "1", "fibre-transverse shear exponent", src, greater_than(0.0))
            .add(&Parameters::K, "K", stress_unit(), "volumetric penalty (10^3 kPa)", src, greater_than(0.0))
            .with_set("guccione", "Guccione benchmark set, converted from kPa (1 kPa = 0.1 N/cm^2)", src, {});
        return t;
    }();
    return table;
}

Guccione::Guccione(const Parameters& p) : p_(p) {}

double Guccione::shear_modulus() const { return 0.5 * p_.C_g * std::max(p_.b_fs, p_.b_t); }

double Guccione::exponent_Q(const Mat3& E, const Vec3& f) const {
    const Vec3 Ef = E * f;
    const double Eff = f.dot(Ef);
    return p_.b_t * E.squaredNorm() + 2.0 * (p_.b_fs - p_.b_t) * Ef.squaredNorm() +
           (p_.b_f - 2.0 * p_.b_fs + p_.b_t) * Eff * Eff;
}

void Guccione::evaluate_kinematics(const Kinematics& k, double, MaterialResponse& out, bool tangent) const {
    const Vec3& f = k.N;
    const Mat3 E = 0.5 * (k.C - Mat3::Identity());
    const Vec3 Ef = E * f;
    const double Eff = f.dot(Ef);
    const double c1 = p_.b_fs - p_.b_t;
    const double c2 = p_.b_f - 2.0 * p_.b_fs + p_.b_t;
    const double Q = p_.b_t * E.squaredNorm() + 2.0 * c1 * Ef.squaredNorm() + c2 * Eff * Eff;
    const Mat3 M = f * f.transpose();
    const Mat3 G = p_.b_t * E + c1 * (f * Ef.transpose() + Ef * f.transpose()) + c2 * Eff * M;  // 𝔹∘E
    const double ce = p_.C_g * std::exp(Q);
    const double J = k.J;
    const double p = p_.K * (J - 1.0);
    const double pt = p + J * p_.K;

    out.S = ce * G + J * p * k.Cinv;
    out.P = k.F * out.S;
    out.sigma = out.P * k.F.transpose() / J;
    out.W = 0.5 * p_.C_g * (std::exp(Q) - 1.0) + 0.5 * p_.K * (J - 1.0) * (J - 1.0);
    if (!tangent) return;

    const Vec3 aF = k.F * f;
    const Mat3 FM = aF * f.transpose();  // F (f⊗f)
    const Mat3 b = k.F * k.F.transpose();
    const Mat3 I = Mat3::Identity();
    // ⊗ terms over the basis {FG, F M, F⁻ᵀ}: 2ce G⊗G + ce c2 M⊗M + J p̃ C⁻¹⊗C⁻¹.
    Eigen::Matrix<double, 9, 3> Gb;
    Gb.col(0) = flatten(k.F * G);
    Gb.col(1) = flatten(FM);
    Gb.col(2) = flatten(k.Finv_t);
    const Eigen::Matrix3d a = Eigen::Vector3d(2.0 * ce, ce * c2, J * pt).asDiagonal();
    // ⊙ terms (coefficients halved): b_t I⊙I, c1 (M⊙I + I⊙M), −2Jp C⁻¹⊙C⁻¹.
    const PushedOdot odot[4] = {{0.5 * ce * p_.b_t, b, I, k.F, k.F},
                                {0.5 * ce * c1, aF * aF.transpose(), I, FM, k.F},
                                {0.5 * ce * c1, b, M, k.F, FM},
                                {-J * p, I, k.Cinv, k.Finv_t, k.Finv_t}};
    assemble_symmetric_tangent<3, 4>(out.A.m, Gb, a, odot, out.S);
}

LawSpec guccione_law() { return law_spec<Guccione>(); }  // the registry entry (registry.cpp)

}  // namespace myoscale::mechanics
