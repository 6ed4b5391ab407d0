// Guccione transversely isotropic law, SPEC.md §6.3(f).
#include "myoscale/mechanics/materials/guccione.hpp"

#include <algorithm>
#include <cmath>

namespace myoscale::mechanics {

namespace {
constexpr double kPa = 0.1;  // 1 kPa = 0.1 N/cm² (SPEC.md §6.3(f))
}

Guccione::Guccione(const Parameters& p) : p_(p) {}

LawSpec Guccione::spec() {
    LawSpec s;
    s.name = "guccione";
    s.description = "Guccione: (C_g/2)(exp(Q) - 1) + (K/2)(J-1)^2, Q = b_f E_ff^2 + b_t(transverse) + "
                    "b_fs(fibre-sheet shear); E non-isochoric";
    s.source = "SPEC.md 6.3(f) (defaults converted from kPa: 1 kPa = 0.1 N/cm^2)";
    s.uses_fibre = true;
    const std::string src = "SPEC.md 6.3(f)";
    auto positive = [](ParameterSpec p) { return bounded_below(std::move(p), 0.0, true); };
    s.parameters = {
        positive(parameter_with_default("C_g", "N/cm^2", "stiffness scale (2 kPa)", src, 2.0 * kPa)),
        positive(parameter_with_default("b_f", "1", "fibre exponent", src, 8.0)),
        positive(parameter_with_default("b_t", "1", "transverse exponent", src, 2.0)),
        positive(parameter_with_default("b_fs", "1", "fibre-transverse shear exponent", src, 4.0)),
        positive(parameter_with_default("K", "N/cm^2", "volumetric penalty (10^3 kPa)", src, 1.0e3 * kPa))};
    s.build = [](const ParameterValues& v) -> std::shared_ptr<const Material> {
        return std::make_shared<Guccione>(Parameters{v.at("C_g"), v.at("b_f"), v.at("b_t"), v.at("b_fs"), v.at("K")});
    };
    return s;
}

ParameterValues Guccione::parameters() const {
    return {{"C_g", p_.C_g}, {"b_f", p_.b_f}, {"b_t", p_.b_t}, {"b_fs", p_.b_fs}, {"K", p_.K}};
}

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

}  // namespace myoscale::mechanics
