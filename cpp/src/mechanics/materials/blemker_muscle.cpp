// Active muscle: quadratic matrix + Blemker-type fibre term, SPEC.md §6.3(d).
#include "myoscale/mechanics/materials/blemker_muscle.hpp"

#include <cmath>

namespace myoscale::mechanics {

CurveValue blemker_active_curve(double s) {
    if (s <= 0.4 || s >= 1.6) return {0.0, 0.0};
    if (s <= 0.6) return {9.0 * (s - 0.4) * (s - 0.4), 18.0 * (s - 0.4)};
    if (s < 1.4) return {1.0 - 4.0 * (1.0 - s) * (1.0 - s), 8.0 * (1.0 - s)};
    return {9.0 * (s - 1.6) * (s - 1.6), 18.0 * (s - 1.6)};
}

double blemker_active_integral(double s) {
    // Pieces of ∫ f_active: 3(s-0.4)³ | 0.024 + (s-0.6) + (4/3)[(1-s)³ - 0.064] | ...
    constexpr double a06 = 0.024;                                  // ∫_0.4^0.6
    constexpr double a14 = a06 + 0.8 - (4.0 / 3.0) * 0.128;        // + ∫_0.6^1.4
    if (s <= 0.4) return 0.0;
    auto cube = [](double x) { return x * x * x; };
    if (s <= 0.6) return 3.0 * cube(s - 0.4);
    if (s < 1.4) return a06 + (s - 0.6) + (4.0 / 3.0) * (cube(1.0 - s) - 0.064);
    if (s < 1.6) return a14 + 3.0 * cube(s - 1.6) + 0.024;
    return a14 + 0.024;
}

namespace {
/// C¹ continuation coefficients P3, P4 of the linear branch.
void linear_branch(const BlemkerFibreParameters& p, double& P3, double& P4) {
    const double e = std::exp(p.P2 * (p.s_lin - 1.0));
    P3 = p.P1 * p.P2 * e;
    P4 = p.P1 * (e - 1.0) - P3 * p.s_lin;
}
}  // namespace

CurveValue blemker_passive_curve(double s, const BlemkerFibreParameters& p) {
    if (s <= 1.0) return {0.0, 0.0};
    if (s < p.s_lin) {
        const double e = std::exp(p.P2 * (s - 1.0));
        return {p.P1 * (e - 1.0), p.P1 * p.P2 * e};
    }
    double P3, P4;
    linear_branch(p, P3, P4);
    return {P3 * s + P4, P3};
}

double blemker_passive_integral(double s, const BlemkerFibreParameters& p) {
    auto exp_part = [&](double t) { return p.P1 * ((std::exp(p.P2 * (t - 1.0)) - 1.0) / p.P2 - (t - 1.0)); };
    if (s <= 1.0) return 0.0;
    if (s < p.s_lin) return exp_part(s);
    double P3, P4;
    linear_branch(p, P3, P4);
    return exp_part(p.s_lin) + 0.5 * P3 * (s * s - p.s_lin * p.s_lin) + P4 * (s - p.s_lin);
}

double blemker_fibre_stress(double lambda_bar, double alpha, const BlemkerFibreParameters& p) {
    const double ls = lambda_bar / p.lambda_ofl;
    const double f = alpha * blemker_active_curve(ls).f + blemker_passive_curve(ls, p).f;
    return p.sigma_max * f * ls;
}

const StructTable<BlemkerMuscle::Parameters>& BlemkerMuscle::parameter_table() {
    static const StructTable<Parameters> table = [] {
        const char* st = stress_unit();
        const std::string d = "SPEC.md 6.3(d)", sets = "the named sets blemker_muscle, blemker_muscle_table6_2";
        StructTable<Parameters> t("blemker_muscle",
                                  "Transversely isotropic active muscle: quadratic matrix + Blemker fibre term "
                                  "sigma_max (alpha f_active + f_passive)(lambda*) lambda* + (K/2)(J-1)^2",
                                  "SPEC.md 6.3(c),(d); eqs 3.53-3.57");
        add_muscle_matrix_parameters(t, sets);
        // Defaults: the member values of BlemkerFibreParameters (their one place).
        t.add(&Parameters::sigma_max, "sigma_max", st, "maximal isometric fibre stress", d, at_least(0.0))
            .add(&Parameters::lambda_ofl, "lambda_ofl", "1", "optimal fibre stretch", d, greater_than(0.0))
            .add(&Parameters::P1, "P1", "1", "passive curve scale", d, at_least(0.0))
            .add(&Parameters::P2, "P2", "1", "passive curve exponent", d, greater_than(0.0))
            .add(&Parameters::s_lin, "s_lin", "1", "start of the linear passive branch (normalised) [A]", d,
                 greater_than(1.0))
            .add_required(&Parameters::K, "K", st, "bulk modulus of U = (K/2)(J - 1)^2", "SPEC.md 6.3(c)",
                          greater_than(0.0), sets)
            .with_set("blemker_muscle", "active muscle: Table 3-1 matrix + Blemker fibre defaults",
                      "Table 3-1; SPEC.md 6.3(c),(d)", muscle_matrix_table_values(5.0e3))
            .with_set("blemker_muscle_table6_2", "active muscle of the 6.2 ageing study (Table 6-2 matrix)",
                      "Table 6-2; SPEC.md 6.3(c),(d), 10", muscle_matrix_table_values(1.0e3));
        return t;
    }();
    return table;
}

BlemkerMuscle::BlemkerMuscle(const Parameters& p) : DecoupledMaterial(p.K), p_(p) {
    require_positive_shear_modulus(law(), "2*(C10 + C01)", shear_modulus());
    // Energy is measured from λ̄ = 1, i.e. λ* = 1/λ_ofl: the curve integrals there are constants.
    const double s0 = 1.0 / p.lambda_ofl;
    active_at_rest_ = blemker_active_integral(s0);
    passive_at_rest_ = blemker_passive_integral(s0, p);
}

IsochoricEnergy BlemkerMuscle::isochoric(const Kinematics& k, double alpha) const {
    IsochoricEnergy w = polynomial_energy(polynomial_of(p_), k.Ib1, k.Ib2);

    const BlemkerFibreParameters& fp = p_;
    const double lb = std::sqrt(k.Ib4);
    const double lo = fp.lambda_ofl;
    const double ls = lb / lo;
    const CurveValue fa = blemker_active_curve(ls);
    const CurveValue fpas = blemker_passive_curve(ls, fp);
    const double f = alpha * fa.f + fpas.f;
    const double df = alpha * fa.df + fpas.df;
    const double sm = fp.sigma_max;
    // W̄_4 and W̄_44 of SPEC.md §6.3(d).
    w.d[2] = sm * f / (2.0 * lo * lb);
    w.dd[2][2] = (sm * df / (lo * lo) - sm * f / (lo * lb)) / (4.0 * lb * lb);
    // W_fibre = ∫_1^λ̄ σ_max f_total(λ/λ_ofl)/λ_ofl dλ = σ_max ∫_{1/λ_ofl}^{λ*} f_total ds.
    w.W += sm * (alpha * (blemker_active_integral(ls) - active_at_rest_) + blemker_passive_integral(ls, fp) -
                 passive_at_rest_);
    return w;
}

LawSpec blemker_muscle_law() { return law_spec<BlemkerMuscle>(); }  // the registry entry (registry.cpp)

}  // namespace myoscale::mechanics
