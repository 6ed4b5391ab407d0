// mechanics/materials: SPEC.md §6 (HE-FD, HE-U parts, HOM-1(a)) and the interface checks.
#include <catch2/catch.hpp>

#include <cmath>
#include <random>
#include <string>
#include <vector>

#include <Eigen/Geometry>

#include "myoscale/core/errors.hpp"
#include "myoscale/core/interrupt.hpp"
#include "myoscale/core/parallel.hpp"
#include "myoscale/mechanics/kinematics.hpp"
#include "myoscale/mechanics/materials/blemker_muscle.hpp"
#include "myoscale/mechanics/materials/decoupled.hpp"
#include "myoscale/mechanics/materials/guccione.hpp"
#include "myoscale/mechanics/materials/material.hpp"
#include "myoscale/mechanics/materials/neo_hookean.hpp"
#include "myoscale/mechanics/materials/registry.hpp"

using namespace myoscale;
using namespace myoscale::mechanics;

namespace {

/// F0 of eq 6.10.
Mat3 F0() {
    Mat3 F;
    F << 1.049, 0.037, 0.0056, 0.028, 1.056, 0.033, 0.027, 0.097, 1.040;
    return F;
}

MaterialResponse eval(const Material& m, const Mat3& F, const Vec3& N, double alpha, bool tangent = true) {
    MaterialResponse r;
    m.evaluate(F, N, alpha, r, tangent);
    return r;
}

struct FdErrors {
    double P_rel, A_rel;
};

/// Central differences with h = 1e-6 of W (for P) and of P (for A), relative to the largest entry (HE-FD).
FdErrors fd_errors(const Material& m, const Mat3& F, const Vec3& N, double alpha) {
    const double h = 1e-6;
    const MaterialResponse r = eval(m, F, N, alpha);
    Mat3 Pfd;
    Mat9 Afd;
    for (int k = 0; k < 3; ++k)
        for (int L = 0; L < 3; ++L) {
            Mat3 Fp = F, Fm = F;
            Fp(k, L) += h;
            Fm(k, L) -= h;
            const MaterialResponse rp = eval(m, Fp, N, alpha), rm = eval(m, Fm, N, alpha);
            Pfd(k, L) = (rp.W - rm.W) / (2 * h);
            Afd.col(3 * k + L) = flatten((rp.P - rm.P) / (2 * h));
        }
    return {(r.P - Pfd).cwiseAbs().maxCoeff() / r.P.cwiseAbs().maxCoeff(),
            (r.A.m - Afd).cwiseAbs().maxCoeff() / r.A.m.cwiseAbs().maxCoeff()};
}

Mat3 random_F(std::mt19937& gen, double amplitude) {
    std::uniform_real_distribution<double> u(-amplitude, amplitude);
    for (;;) {
        Mat3 F = Mat3::Identity();
        for (int a = 0; a < 9; ++a) F.data()[a] += u(gen);
        if (F.determinant() > 0.5) return F;
    }
}

Mat3 random_rotation(std::mt19937& gen) {
    std::normal_distribution<double> n(0.0, 1.0);
    Eigen::Quaterniond q(n(gen), n(gen), n(gen), n(gen));
    return q.normalized().toRotationMatrix();
}

/// Stretch λ along the unit N, λ^{-1/2} across (isochoric), plus a small perturbation.
Mat3 fibre_stretch(const Vec3& N, double lambda, const Mat3& perturbation) {
    const Mat3 M = N * N.transpose();
    return lambda * M + (Mat3::Identity() - M) / std::sqrt(lambda) + perturbation;
}

const Vec3 kFibre = Vec3(0.3, -0.5, 0.81).normalized();

double rel(double a, double b) { return std::abs(a - b) / std::abs(b); }

/// HOM-1(a): 1e-8 relative, but SPEC prints the references with 8 significant
/// digits, whose rounding alone is up to 3e-8 relative; so the tolerance is the
/// coarser of 1e-8·|ref| and half a unit of the last printed decimal (`decimals`).
bool matches_printed(double value, double ref, int decimals) {
    const double tol = std::max(1e-8 * std::abs(ref), 0.5 * std::pow(10.0, -decimals));
    return std::abs(value - ref) <= tol;
}

}  // namespace

// ---------------------------------------------------------------- HE-FD ------

TEST_CASE("HE_FD: every named set matches central differences at F0 and at random F", "[materials][HE-FD]") {
    std::mt19937 gen(2024);
    for (const auto& set : named_parameter_sets()) {
        INFO("set " << set.name);
        const auto m = make_named_material(set.name);
        std::vector<Mat3> Fs = {F0()};
        for (int t = 0; t < 3; ++t) Fs.push_back(random_F(gen, 0.15));
        for (const Mat3& F : Fs)
            for (double alpha : {0.0, 0.6}) {
                const FdErrors e = fd_errors(*m, F, kFibre, alpha);
                CHECK(e.P_rel <= 1e-6);
                CHECK(e.A_rel <= 1e-6);
            }
    }
}

TEST_CASE("HE_FD: Blemker muscle in every branch of the force-length curves", "[materials][HE-FD]") {
    const auto m = make_named_material("blemker_muscle");
    std::mt19937 gen(7);
    std::uniform_real_distribution<double> u(-0.004, 0.004);
    // λ* = λ̄/λ_ofl in: active zero below 0.4, rising (0.4, 0.6], plateau (0.6, 1.4) with passive
    // zero and exponential, falling [1.4, 1.6) on the linear passive branch, zero above 1.6.
    for (double s : {0.3, 0.5, 0.8, 1.2, 1.5, 1.8}) {
        for (double alpha : {0.0, 0.25, 1.0}) {
            Mat3 pert;
            for (int a = 0; a < 9; ++a) pert.data()[a] = u(gen);
            const Mat3 F = fibre_stretch(kFibre, s * 1.4, pert);
            const FdErrors e = fd_errors(*m, F, kFibre, alpha);
            INFO("lambda* = " << s << ", alpha = " << alpha);
            CHECK(e.P_rel <= 1e-6);
            CHECK(e.A_rel <= 1e-6);
        }
    }
}

TEST_CASE("HE_FD: asymmetric CT in fibre tension and in fibre compression", "[materials][HE-FD]") {
    const auto m = make_named_material("asymmetric_ct");
    for (double lambda : {0.85, 0.95, 1.05, 1.2}) {
        const Mat3 F = fibre_stretch(kFibre, lambda, 0.01 * F0());
        INFO("lambda = " << lambda << ", I4 = " << kFibre.dot(F.transpose() * F * kFibre));
        const FdErrors e = fd_errors(*m, F, kFibre, 0.0);
        CHECK(e.P_rel <= 1e-6);
        CHECK(e.A_rel <= 1e-6);
    }
}

TEST_CASE("HE_FD: full-index accessor is A_iJkL = dP_iJ/dF_kL", "[materials][HE-FD]") {
    const auto m = make_named_material("ct_eq67");
    const MaterialResponse r = eval(*m, F0(), Vec3::Zero(), 0.0);
    const double h = 1e-6;
    Mat3 Fp = F0(), Fm = F0();
    Fp(2, 1) += h;  // k = 2, L = 1 (0-based)
    Fm(2, 1) -= h;
    const Mat3 dP = (eval(*m, Fp, Vec3::Zero(), 0).P - eval(*m, Fm, Vec3::Zero(), 0).P) / (2 * h);
    for (int i = 0; i < 3; ++i)
        for (int J = 0; J < 3; ++J) CHECK(r.A(i, J, 2, 1) == Approx(dP(i, J)).margin(1e-5));
}

// ---------------------------------------------------------------- HOM-1(a) ---

TEST_CASE("HOM_1: (a) CT eq 6.7 material values at F0", "[materials][HOM-1]") {
    const auto m = make_named_material("ct_eq67");
    const MaterialResponse r = eval(*m, F0(), Vec3::Zero(), 0.0);
    CHECK(matches_printed(r.P(0, 0), 161.44393, 5));
    CHECK(matches_printed(r.P(1, 1), 161.04342, 5));
    CHECK(matches_printed(r.P(2, 2), 162.75691, 5));
    CHECK(matches_printed(r.P(1, 2), -12.239345, 6));
    CHECK(matches_printed(r.A(0, 0, 0, 0), 1226.1719, 4));
    CHECK(matches_printed(r.A(2, 2, 2, 2), 1252.6582, 4));
    CHECK(matches_printed(r.A(0, 1, 0, 1), 21.917592, 6));
    CHECK(matches_printed(r.A(0, 1, 1, 0), -131.19941, 5));
}

TEST_CASE("HOM_1: (a) passive muscle (K = 500) material values at F0", "[materials][HOM-1]") {
    const auto m = make_named_material("muscle_matrix_sec6_3");
    const MaterialResponse r = eval(*m, F0(), Vec3::Zero(), 0.0);
    CHECK(matches_printed(r.P(0, 0), 80.677499, 6));
    CHECK(matches_printed(r.P(2, 2), 81.526048, 6));
    CHECK(matches_printed(r.A(0, 0, 0, 0), 606.14911, 5));
}

// ---------------------------------------------------------------- HE-U -------

TEST_CASE("HE_U: Guccione reference P(F0), kPa reference converted to N/cm^2", "[materials][HE-U]") {
    const auto m = make_named_material("guccione");  // K = 10^3 kPa = 100 N/cm^2
    Mat3 Pref_kPa;
    Pref_kPa << 162.44890, -3.83510, -3.63750, -5.24728, 161.20319, -14.54614, -0.48485, -4.74777, 163.46252;
    const Mat3 Pref = 0.1 * Pref_kPa;
    const MaterialResponse r = eval(*m, F0(), Vec3::UnitX(), 0.0);
    // The reference is printed to 1e-5 kPa; compare relative to the largest entry.
    CHECK((r.P - Pref).cwiseAbs().maxCoeff() / Pref.cwiseAbs().maxCoeff() < 1e-7);
}

TEST_CASE("HE_U: P(I) = 0 for the passive laws", "[materials][HE-U]") {
    for (const auto& set : named_parameter_sets()) {
        INFO("set " << set.name);
        const auto m = make_named_material(set.name);
        const MaterialResponse r = eval(*m, Mat3::Identity(), kFibre, 0.0);
        CHECK(r.P.cwiseAbs().maxCoeff() < 1e-12);
        CHECK(std::abs(r.W) < 1e-12);
    }
    // Active fibres at the reference length are not stress free (λ* = 1/λ_ofl is on the plateau).
    const auto m = make_named_material("blemker_muscle");
    CHECK(eval(*m, Mat3::Identity(), kFibre, 1.0).P.norm() > 1.0);
}

TEST_CASE("HE_U: frame indifference P(QF) = Q P(F) and A consistent", "[materials][HE-U]") {
    std::mt19937 gen(99);
    for (const auto& set : named_parameter_sets()) {
        INFO("set " << set.name);
        const auto m = make_named_material(set.name);
        for (int t = 0; t < 3; ++t) {
            const Mat3 F = t == 0 ? F0() : random_F(gen, 0.2);
            const Mat3 Q = random_rotation(gen);
            const MaterialResponse r = eval(*m, F, kFibre, 0.5), rq = eval(*m, Q * F, kFibre, 0.5);
            const double scale = r.P.cwiseAbs().maxCoeff();
            CHECK((rq.P - Q * r.P).cwiseAbs().maxCoeff() <= 1e-12 * scale);
            CHECK((rq.sigma - Q * r.sigma * Q.transpose()).cwiseAbs().maxCoeff() <= 1e-12 * scale);
            CHECK((rq.S - r.S).cwiseAbs().maxCoeff() <= 1e-12 * scale);
            CHECK(std::abs(rq.W - r.W) <= 1e-12 * std::max(1.0, std::abs(r.W)));
            // A(QF)_iJkL = Q_ia Q_kb A(F)_aJbL
            double err = 0;
            for (int i = 0; i < 3; ++i)
                for (int J = 0; J < 3; ++J)
                    for (int k = 0; k < 3; ++k)
                        for (int L = 0; L < 3; ++L) {
                            double a = 0;
                            for (int p = 0; p < 3; ++p)
                                for (int q = 0; q < 3; ++q) a += Q(i, p) * Q(k, q) * r.A(p, J, q, L);
                            err = std::max(err, std::abs(rq.A(i, J, k, L) - a));
                        }
            CHECK(err <= 1e-11 * r.A.m.cwiseAbs().maxCoeff());
        }
    }
}

TEST_CASE("HE_U: Blemker fibre stress table (alpha = 1 and alpha = 0)", "[materials][HE-U]") {
    const BlemkerFibreParameters p;  // SPEC.md §6.3(d) defaults
    const std::vector<double> lb = {0.7, 0.84, 0.9, 1.0, 1.1, 1.25, 1.4, 1.6, 1.96, 2.1};
    const std::vector<double> s1 = {1.35, 6.48, 9.44606, 14.43149, 19.24198, 25.55576, 30.0, 34.17369, 42.44773, 54.13932};
    for (std::size_t i = 0; i < lb.size(); ++i) {
        INFO("lambda_bar = " << lb[i]);
        CHECK(rel(blemker_fibre_stress(lb[i], 1.0, p), s1[i]) < 1e-4);
    }
    CHECK(rel(blemker_fibre_stress(1.6, 0.0, p), 2.68681) < 1e-4);
    CHECK(rel(blemker_fibre_stress(1.96, 0.0, p), 27.32773) < 1e-4);
    CHECK(rel(blemker_fibre_stress(2.1, 0.0, p), 50.08932) < 1e-4);
    CHECK(blemker_fibre_stress(1.3, 0.0, p) == 0.0);
}

TEST_CASE("HE_U: the Blemker law's own stress carries sigma_fibre (isochoric stretch along N)", "[materials][HE-U]") {
    // σ(fibre law) − σ(matrix alone) = σ_fibre (N⊗N − I/3) at J = 1, N = e3 (SPEC.md §6.2, §6.3(d)).
    const auto muscle = make_named_material("blemker_muscle");
    const auto matrix = make_named_material("muscle_matrix_table3_1");
    const BlemkerFibreParameters p;
    for (double lb : {0.84, 1.1, 1.6, 2.1})
        for (double alpha : {0.0, 1.0}) {
            const Mat3 F = Eigen::Vector3d(1 / std::sqrt(lb), 1 / std::sqrt(lb), lb).asDiagonal();
            const Mat3 ds = eval(*muscle, F, Vec3::UnitZ(), alpha).sigma - eval(*matrix, F, Vec3::UnitZ(), alpha).sigma;
            const double expect = blemker_fibre_stress(lb, alpha, p);
            CHECK(ds(2, 2) - ds(0, 0) == Approx(expect).epsilon(1e-9).margin(1e-12));
            CHECK(ds(2, 2) == Approx(2.0 * expect / 3.0).epsilon(1e-9).margin(1e-12));
        }
}

// ---------------------------------------------------------------- frame, moduli --

TEST_CASE("Guccione: frame-free Q and S equal the (f, s, n) frame form of SPEC 6.3(f)", "[materials][guccione]") {
    const Guccione g({0.2, 8.0, 2.0, 4.0, 100.0});
    std::mt19937 gen(3);
    for (int t = 0; t < 4; ++t) {
        const Mat3 F = random_F(gen, 0.2);
        const Vec3 f = (t == 0 ? Vec3::UnitX() : Vec3(random_F(gen, 1.0).col(0))).normalized();
        const Mat3 R = fibre_frame(f);
        CHECK((R.transpose() * R - Mat3::Identity()).cwiseAbs().maxCoeff() < 1e-14);
        const Mat3 E = 0.5 * (F.transpose() * F - Mat3::Identity());
        const Mat3 El = R.transpose() * E * R;
        Mat3 B;
        B << 8, 4, 4, 4, 2, 2, 4, 2, 2;
        double Q = 0;
        for (int a = 0; a < 3; ++a)
            for (int b = 0; b < 3; ++b) Q += B(a, b) * El(a, b) * El(a, b);
        CHECK(g.exponent_Q(E, f) == Approx(Q).epsilon(1e-13));
        const double J = F.determinant();
        const Mat3 S = 0.2 * std::exp(Q) * R * B.cwiseProduct(El) * R.transpose() +
                       J * 100.0 * (J - 1) * (F.transpose() * F).inverse();
        CHECK((eval(g, F, f, 0).S - S).cwiseAbs().maxCoeff() < 1e-12 * S.cwiseAbs().maxCoeff());
    }
}

TEST_CASE("Small-strain shear and bulk moduli match the response of the isotropic laws", "[materials]") {
    for (const char* name : {"tendon", "ct_soft", "ct_eq67", "rubber_5_3", "mooney_rivlin_beam", "muscle_matrix_sec6_3",
                             "blemker_muscle", "asymmetric_ct"}) {
        INFO("set " << name);
        const auto m = make_named_material(name);
        const double g = 1e-7;
        Mat3 F = Mat3::Identity();
        F(0, 1) = g;  // simple shear in the plane normal to the fibre's e3... fibre below is e3
        CHECK(eval(*m, F, Vec3::UnitZ(), 0).P(0, 1) / g == Approx(m->shear_modulus()).epsilon(1e-5));
        const double e = 1e-8;
        const Mat3 Fv = (1 + e) * Mat3::Identity();
        CHECK(eval(*m, Fv, Vec3::UnitZ(), 0).P(0, 0) / (3 * e) == Approx(m->bulk_modulus()).epsilon(1e-5));
    }
    const auto g = make_named_material("guccione");
    CHECK(g->shear_modulus() == Approx(0.5 * 0.2 * 4.0));
    CHECK(g->bulk_modulus() == Approx(100.0));
}

// ---------------------------------------------------------------- arrays, labels --

TEST_CASE("evaluate_points equals point-wise evaluation; MaterialAssignment dispatches by label", "[materials]") {
    const auto muscle = make_named_material("blemker_muscle");
    const auto ct = make_named_material("ct_medium");
    std::mt19937 gen(5);
    const Index n = 40;
    std::vector<double> F(9 * n), N(3 * n), alpha(n);
    std::vector<std::int64_t> labels(n);
    for (Index p = 0; p < n; ++p) {
        const Mat3 Fp = random_F(gen, 0.1);
        for (int i = 0; i < 3; ++i)
            for (int J = 0; J < 3; ++J) F[9 * p + 3 * i + J] = Fp(i, J);
        N[3 * p] = 0.2;
        N[3 * p + 1] = 2.0;  // not unit: normalised
        N[3 * p + 2] = -0.4;
        alpha[p] = (p % 5) / 4.0;
        labels[p] = (p % 3 == 0) ? 7 : 2;
    }
    std::vector<double> P(9 * n), A(81 * n), W(n), sigma(9 * n), S(9 * n);
    MaterialAssignment assign;
    assign.assign(2, muscle);
    assign.assign(7, ct);
    assign.evaluate(labels.data(), {F.data(), N.data(), alpha.data(), n},
                    {P.data(), S.data(), sigma.data(), W.data(), A.data()});
    for (Index p = 0; p < n; ++p) {
        Mat3 Fp;
        for (int i = 0; i < 3; ++i)
            for (int J = 0; J < 3; ++J) Fp(i, J) = F[9 * p + 3 * i + J];
        const Material& law = labels[p] == 2 ? *muscle : *ct;
        const MaterialResponse r = eval(law, Fp, Vec3(0.2, 2.0, -0.4).normalized(), alpha[p]);
        CHECK(P[9 * p + 5] == Approx(r.P(1, 2)).margin(1e-13));
        CHECK(sigma[9 * p + 1] == Approx(r.sigma(0, 1)).margin(1e-13));
        CHECK(W[p] == Approx(r.W).margin(1e-13));
        CHECK(A[81 * p + 9 * 4 + 7] == Approx(r.A.m(4, 7)).margin(1e-11));
    }
    CHECK(assign.max_bulk_modulus() == Approx(2.5e4));
    CHECK(assign.max_shear_modulus() == Approx(30.0));
    labels[11] = 3;
    CHECK_THROWS_AS(assign.evaluate(labels.data(), {F.data(), N.data(), alpha.data(), n}, {P.data()}), InputError);
    CHECK_THROWS_WITH(assign.material(3), Catch::Contains("no material assigned to label 3"));
}

// ---------------------------------------------------------------- bad input ----

TEST_CASE("Bad input: inverted F is a typed InvertedConfigurationError naming the point", "[materials][errors]") {
    const auto m = make_named_material("ct_soft");
    MaterialResponse r;
    Mat3 F = Mat3::Identity();
    F(2, 2) = -0.1;
    CHECK_THROWS_AS(m->evaluate(F, Vec3::Zero(), 0, r), InvertedConfigurationError);
    CHECK_THROWS_AS(m->evaluate(Mat3::Zero(), Vec3::Zero(), 0, r), InvertedConfigurationError);
    std::vector<double> Fs(27, 0.0);
    for (int p = 0; p < 3; ++p)
        for (int a = 0; a < 3; ++a) Fs[9 * p + 4 * a] = 1.0;
    Fs[9 * 1 + 8] = -1.0;  // point 1 inverted
    Fs[9 * 2 + 8] = -1.0;  // point 2 inverted too: the lowest is reported
    std::vector<double> P(27);
    CHECK_THROWS_WITH(evaluate_points(*m, {Fs.data(), nullptr, nullptr, 3}, {P.data()}),
                      Catch::Contains("at point 1"));
}

TEST_CASE("Bad input: non-finite F, zero fibre, alpha outside [0, 1]", "[materials][errors]") {
    const auto m = make_named_material("blemker_muscle");
    MaterialResponse r;
    Mat3 F = Mat3::Identity();
    F(0, 1) = std::nan("");
    CHECK_THROWS_AS(m->evaluate(F, kFibre, 0, r), InputError);
    CHECK_THROWS_WITH(m->evaluate(F0(), Vec3::Zero(), 0.5, r), Catch::Contains("zero length"));
    CHECK_THROWS_WITH(m->evaluate(F0(), kFibre, 1.5, r), Catch::Contains("alpha must lie in [0, 1]"));
    CHECK_THROWS_WITH(m->evaluate(F0(), kFibre, -0.1, r), Catch::Contains("alpha"));
    std::vector<double> Fs(9, 0.0);
    Fs[0] = Fs[4] = Fs[8] = 1.0;
    std::vector<double> P(9);
    CHECK_THROWS_WITH(evaluate_points(*m, {Fs.data(), nullptr, nullptr, 1}, {P.data()}),
                      Catch::Contains("needs fibres"));
}

TEST_CASE("Registry: unknown, missing and out-of-range parameters are clear errors", "[materials][errors]") {
    CHECK_THROWS_WITH(make_material("neo_hooke", {}), Catch::Contains("unknown material law 'neo_hooke'"));
    CHECK_THROWS_WITH(make_named_material("ct_squishy"), Catch::Contains("unknown material parameter set"));
    CHECK_THROWS_WITH(make_material("reduced_polynomial", {{"C10", 1.0}}), Catch::Contains("missing") && Catch::Contains("K"));
    CHECK_THROWS_WITH(make_material("reduced_polynomial", {{"C10", 1.0}, {"K", 1.0}, {"C40", 1.0}}),
                      Catch::Contains("unknown parameter 'C40'"));
    CHECK_THROWS_WITH(make_material("reduced_polynomial", {{"C10", 1.0}, {"K", 0.0}}),
                      Catch::Contains("reduced_polynomial.K = 0 N/cm^2 is outside (0, inf)"));
    CHECK_THROWS_WITH(make_material("reduced_polynomial", {{"C10", 0.0}, {"K", 1.0}}), Catch::Contains("shear modulus"));
    CHECK_THROWS_WITH(make_material("muscle_matrix", {{"C10", 1.0}, {"C01", -1.0}, {"K", 1.0}}),
                      Catch::Contains("2*(C10 + C01)"));
    CHECK_NOTHROW(make_material("muscle_matrix", {{"C10", 6.43}, {"C01", -3.80}, {"K", 500.0}}));
    CHECK_THROWS_WITH(make_named_material("guccione", {{"b_f", 0.0}}), Catch::Contains("b_f"));
    CHECK_THROWS_WITH(make_named_material("guccione", {{"C_g", -1.0}}), Catch::Contains("C_g"));
    CHECK_THROWS_WITH(make_named_material("blemker_muscle", {{"sigma_max", -1.0}}), Catch::Contains("sigma_max"));
    CHECK_NOTHROW(make_named_material("blemker_muscle", {{"sigma_max", 0.0}}));
    CHECK_THROWS_WITH(make_named_material("blemker_muscle", {{"lambda_ofl", 0.0}}), Catch::Contains("lambda_ofl"));
    CHECK_THROWS_WITH(make_named_material("tendon", {{"K", std::nan("")}}),
                      Catch::Contains("reduced_polynomial.K = nan"));
    // Every named set builds and reports its parameters back unchanged.
    for (const auto& s : named_parameter_sets()) {
        const auto m = make_named_material(s.name);
        CHECK(m->law() == s.model);
        for (const auto& kv : s.values) CHECK(m->parameters().at(kv.first) == kv.second);
    }
}

// ---------------------------------------------------------------- §6.2 literally --

namespace {
/// ℂ of SPEC.md §6.2 transcribed term by term with otimes/odot (the slow reference).
Tensor4 spec62_material_tangent(const Kinematics& k, const IsochoricEnergy& w, double K) {
    const Mat3 I = Mat3::Identity(), Ci = k.Cinv, M = k.N * k.N.transpose();
    const Mat3 B2 = k.I1 * I - k.C;
    const Mat3 d[3] = {k.J23 * I - k.Ib1 / 3 * Ci, k.J43 * B2 - 2 * k.Ib2 / 3 * Ci, k.J23 * M - k.Ib4 / 3 * Ci};
    Tensor4 dd[3];
    dd[0].m = -(k.J23 / 3) * (otimes(I, Ci).m + otimes(Ci, I).m) + k.Ib1 / 9 * otimes(Ci, Ci).m +
              k.Ib1 / 3 * odot(Ci, Ci).m;
    dd[1].m = -(2 * k.J43 / 3) * (otimes(B2, Ci).m + otimes(Ci, B2).m) + k.J43 * (otimes(I, I).m - odot(I, I).m) +
              4 * k.Ib2 / 9 * otimes(Ci, Ci).m + 2 * k.Ib2 / 3 * odot(Ci, Ci).m;
    dd[2].m = -(k.J23 / 3) * (otimes(M, Ci).m + otimes(Ci, M).m) + k.Ib4 / 9 * otimes(Ci, Ci).m +
              k.Ib4 / 3 * odot(Ci, Ci).m;
    const double p = K * (k.J - 1), pt = p + k.J * K;
    Tensor4 C;
    for (int a = 0; a < 3; ++a) {
        for (int b = 0; b < 3; ++b) C.m += 4 * w.dd[a][b] * otimes(d[a], d[b]).m;
        C.m += 4 * w.d[a] * dd[a].m;
    }
    C.m += k.J * pt * otimes(Ci, Ci).m - 2 * k.J * p * odot(Ci, Ci).m;
    return C;
}
}  // namespace

TEST_CASE("HE_FD: fast tangent equals eq 5.20 push-forward of the literal SPEC 6.2 material tangent",
          "[materials][HE-FD]") {
    std::mt19937 gen(11);
    for (const char* name : {"mooney_rivlin_beam", "muscle_matrix_sec6_3", "blemker_muscle", "asymmetric_ct", "tendon"}) {
        INFO("set " << name);
        const auto m = make_named_material(name);
        const auto* dm = dynamic_cast<const DecoupledMaterial*>(m.get());
        REQUIRE(dm != nullptr);
        for (int t = 0; t < 3; ++t) {
            const Mat3 F = t == 0 ? F0() : random_F(gen, 0.2);
            const Kinematics k = compute_kinematics(F, kFibre);
            const MaterialResponse r = eval(*m, F, kFibre, 0.8);
            const Tensor4 A = first_elasticity_tensor(F, spec62_material_tangent(k, dm->isochoric(k, 0.8), m->bulk_modulus()), r.S);
            CHECK((A.m - r.A.m).cwiseAbs().maxCoeff() <= 1e-12 * r.A.m.cwiseAbs().maxCoeff());
        }
    }
}

TEST_CASE("HE_FD: Guccione tangent equals eq 5.20 push-forward of its literal material tangent", "[materials][HE-FD]") {
    const Guccione g({0.2, 8.0, 2.0, 4.0, 100.0});
    std::mt19937 gen(13);
    for (int t = 0; t < 3; ++t) {
        const Mat3 F = t == 0 ? F0() : random_F(gen, 0.2);
        const Kinematics k = compute_kinematics(F, kFibre);
        const MaterialResponse r = eval(g, F, kFibre, 0.0);
        const Mat3 I = Mat3::Identity(), M = kFibre * kFibre.transpose();
        const Mat3 E = 0.5 * (k.C - I);
        const double Eff = kFibre.dot(E * kFibre), c1 = 4.0 - 2.0, c2 = 8.0 - 8.0 + 2.0;
        const Mat3 G = 2.0 * E + c1 * (kFibre * (E * kFibre).transpose() + (E * kFibre) * kFibre.transpose()) + c2 * Eff * M;
        const double ce = 0.2 * std::exp(g.exponent_Q(E, kFibre)), p = 100.0 * (k.J - 1), pt = p + k.J * 100.0;
        Tensor4 C;
        C.m = ce * (2 * otimes(G, G).m + 2.0 * odot(I, I).m + c1 * (odot(M, I).m + odot(I, M).m) + c2 * otimes(M, M).m) +
              k.J * pt * otimes(k.Cinv, k.Cinv).m - 2 * k.J * p * odot(k.Cinv, k.Cinv).m;
        const Tensor4 A = first_elasticity_tensor(F, C, r.S);
        CHECK((A.m - r.A.m).cwiseAbs().maxCoeff() <= 1e-12 * r.A.m.cwiseAbs().maxCoeff());
    }
}

// ---------------------------------------------------------------- registry = tables --

TEST_CASE("Registry: every law is a registered parameter table and its sets are the table's sets",
          "[materials][registry]") {
    std::size_t n_sets = 0;
    for (const auto& law : material_laws()) {
        INFO("law " << law.name());
        const ParameterTable& t = parameter_table(law.name());  // registered under the law's name
        CHECK(&t == law.table);
        n_sets += t.sets().size();
        for (const auto& s : t.sets()) CHECK(&named_parameter_set(s.name) != nullptr);
        for (const auto& p : t.parameters()) CHECK(!p.unit.empty());
    }
    CHECK(n_sets == named_parameter_sets().size());
    // Blemker fibre defaults: the members of BlemkerFibreParameters, nowhere else.
    const BlemkerFibreParameters d;
    const auto v = make_named_material("blemker_muscle")->parameters();
    CHECK(v.at("sigma_max") == d.sigma_max);
    CHECK(v.at("lambda_ofl") == d.lambda_ofl);
    CHECK(v.at("P1") == d.P1);
    CHECK(v.at("P2") == d.P2);
    CHECK(v.at("s_lin") == d.s_lin);
}

TEST_CASE("HE_FD: neo-Hookean matches its closed form and central differences", "[materials][HE-FD]") {
    const auto m = make_material("neo_hookean", {{"mu", 3.0}, {"lambda", 20.0}});
    CHECK(m->shear_modulus() == 3.0);
    CHECK(m->bulk_modulus() == Approx(20.0 + 2.0));
    std::mt19937 gen(5);
    for (int t = 0; t < 4; ++t) {
        const Mat3 F = t == 0 ? F0() : random_F(gen, 0.2);
        const MaterialResponse r = eval(*m, F, kFibre, 0.0);
        const double lnJ = std::log(F.determinant());
        const Mat3 Fit = F.inverse().transpose();
        const Mat3 P = 3.0 * (F - Fit) + 20.0 * lnJ * Fit;
        CHECK((r.P - P).cwiseAbs().maxCoeff() <= 1e-13 * P.cwiseAbs().maxCoeff());
        CHECK(r.W == Approx(1.5 * ((F.transpose() * F).trace() - 3.0) - 3.0 * lnJ + 10.0 * lnJ * lnJ).epsilon(1e-13));
        const FdErrors e = fd_errors(*m, F, kFibre, 0.0);
        CHECK(e.P_rel <= 1e-6);
        CHECK(e.A_rel <= 1e-6);
    }
}

TEST_CASE("Materials: overflow is a NumericalError naming the point, never a silent NaN", "[materials][errors]") {
    const auto m = make_named_material("rubber_5_3");
    MaterialResponse r;
    CHECK_THROWS_AS(m->evaluate(1e120 * Mat3::Identity(), kFibre, 0.0, r), NumericalError);
    std::vector<double> Fs(18, 0.0);
    Fs[0] = Fs[4] = Fs[8] = 1.0;
    Fs[9] = Fs[13] = Fs[17] = 1e120;
    std::vector<double> P(18), A(162);
    CHECK_THROWS_WITH(evaluate_points(*m, {Fs.data(), nullptr, nullptr, 2}, {P.data(), nullptr, nullptr, nullptr, A.data()}),
                      Catch::Contains("at point 1") && Catch::Contains("overflow"));
    // det F finite but the response overflows (large stretch of a cubic law)
    Fs[9] = 1e60;
    Fs[13] = Fs[17] = 1e-60;
    CHECK_THROWS_AS(evaluate_points(*m, {Fs.data(), nullptr, nullptr, 2}, {P.data()}), NumericalError);
}

TEST_CASE("Materials: 10^5 requested threads are capped; an interrupt stops the loop", "[materials][threads]") {
    const auto m = make_named_material("tendon");
    const Index n = 1000;
    std::vector<double> Fs(9 * n, 0.0), P(9 * n), P1(9 * n);
    for (Index p = 0; p < n; ++p) Fs[9 * p] = Fs[9 * p + 4] = Fs[9 * p + 8] = 1.0 + 1e-4 * p;
    evaluate_points(*m, {Fs.data(), nullptr, nullptr, n}, {P.data()}, 100000);
    evaluate_points(*m, {Fs.data(), nullptr, nullptr, n}, {P1.data()}, 1);
    CHECK(P == P1);
    request_interrupt();
    CHECK_THROWS_AS(evaluate_points(*m, {Fs.data(), nullptr, nullptr, n}, {P.data()}), Interrupted);
    clear_interrupt();
}
