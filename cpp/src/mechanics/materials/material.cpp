// The common material interface: input checks and array evaluation (SPEC.md §6).
#include "myoscale/mechanics/materials/material.hpp"

#include <cmath>
#include <exception>
#include <limits>

#include "myoscale/core/interrupt.hpp"
#include "myoscale/core/parallel.hpp"
#include "myoscale/core/validate.hpp"

#ifdef MYOSCALE_HAVE_OPENMP
#include <omp.h>
#endif

namespace myoscale::mechanics {

namespace {

using RowMat3 = Eigen::Matrix<double, 3, 3, Eigen::RowMajor>;

std::string at_point(Index point) {
    return point < 0 ? std::string() : " at point " + std::to_string(point);
}

/// Evaluate one point of the arrays into the outputs (the body of every loop).
void evaluate_one(const Material& law, const PointArrays& in, const ResponseArrays& out, Index p,
                  MaterialResponse& r) {
    const Mat3 F = Eigen::Map<const RowMat3>(in.F + 9 * p);
    const Vec3 N = in.N ? Vec3(Eigen::Map<const Vec3>(in.N + 3 * p)) : Vec3::Zero();
    const double alpha = in.alpha ? in.alpha[p] : 0.0;
    const Vec3 n = check_material_point(F, N, alpha, law.uses_fibre(), p);
    law.evaluate_kinematics(compute_kinematics(F, n), alpha, r, out.A != nullptr);
    check_material_response(r, out.A != nullptr, p);
    if (out.P) Eigen::Map<RowMat3>(out.P + 9 * p) = r.P;
    if (out.S) Eigen::Map<RowMat3>(out.S + 9 * p) = r.S;
    if (out.sigma) Eigen::Map<RowMat3>(out.sigma + 9 * p) = r.sigma;
    if (out.W) out.W[p] = r.W;
    if (out.A) Eigen::Map<Mat9>(out.A + 81 * p) = r.A.m;
}

/// Run body(p, scratch) for p in [0, n) in parallel; rethrow the error of the
/// lowest failing p. threads <= 0: the OpenMP default. Every block polls for an
/// interrupt every kPollPoints points; on one, all blocks stop and Interrupted
/// is thrown after the region (the outputs are then incomplete).
template <class Body>
void parallel_points(Index n, int threads, Body body) {
    constexpr Index kPollPoints = 256;
    parallel_blocks(n, block_count(n, threads, 1), [&](int, Index begin, Index end) {
        MaterialResponse r;
        for (Index p = begin; p < end; ++p) {
            if ((p - begin) % kPollPoints == 0 && interrupt_requested()) return;
            body(p, r);
        }
    });
    check_interrupt("material evaluation");
}

bool all_finite(const Mat3& m) { return m.allFinite(); }

}  // namespace

Vec3 check_material_point(const Mat3& F, const Vec3& N, double alpha, bool uses_fibre, Index point) {
    for (int a = 0; a < 9; ++a)
        if (!std::isfinite(F.data()[a]))
            throw InputError("F has a non-finite entry" + at_point(point) + " (" + format_number(F.data()[a]) +
                             ")");
    const double J = F.determinant();
    if (!std::isfinite(J))
        throw NumericalError("det F = " + format_number(J) + at_point(point) +
                             ": overflow (|F| too large for double precision, largest |F_ij| = " +
                             format_number(F.cwiseAbs().maxCoeff()) + ")");
    if (!(J > 0.0))
        throw InvertedConfigurationError("det F = " + format_number(J) + " <= 0" + at_point(point) +
                                         ": the configuration is inverted; cut the load or Newton step");
    if (!std::isfinite(alpha) || alpha < 0.0 || alpha > 1.0)
        throw InputError("activation alpha must lie in [0, 1]" + at_point(point) + ", got " +
                         format_number(alpha));
    if (!uses_fibre) return Vec3::Zero();
    if (!N.allFinite())
        throw InputError("fibre direction has a non-finite entry" + at_point(point));
    const double len = N.norm();
    if (!(len > 1e-12))
        throw InputError("fibre direction has zero length" + at_point(point) +
                         "; this law needs a reference fibre direction N (it is normalised if not unit)");
    return N / len;
}

void check_material_response(const MaterialResponse& r, bool tangent, Index point) {
    const char* bad = !all_finite(r.P)                ? "P"
                      : !all_finite(r.S)              ? "S"
                      : !all_finite(r.sigma)          ? "sigma"
                      : !std::isfinite(r.W)           ? "W"
                      : tangent && !r.A.m.allFinite() ? "A"
                                                      : nullptr;
    if (bad)
        throw NumericalError(std::string("the material response ") + bad + " is not finite" + at_point(point) +
                             ": overflow in the law's formulas (the deformation is too large for double precision)");
}

void Material::evaluate(const Mat3& F, const Vec3& N, double alpha, MaterialResponse& out, bool tangent) const {
    const Vec3 n = check_material_point(F, N, alpha, uses_fibre());
    evaluate_kinematics(compute_kinematics(F, n), alpha, out, tangent);
    check_material_response(out, tangent);
}

void evaluate_points(const Material& law, const PointArrays& in, const ResponseArrays& out, int threads) {
    if (in.n < 0) throw InputError("number of points must be >= 0, got " + std::to_string(in.n));
    if (in.n > 0 && !in.F) throw InputError("F array is missing");
    if (in.n > 0 && law.uses_fibre() && !in.N)
        throw InputError("law '" + law.law() + "' needs fibres: a fibre direction per point (N x 3 array)");
    parallel_points(in.n, threads, [&](Index p, MaterialResponse& r) { evaluate_one(law, in, out, p, r); });
}

// --- MaterialAssignment ------------------------------------------------------

void MaterialAssignment::assign(std::int64_t label, std::shared_ptr<const Material> law) {
    if (!law) throw InputError("material for label " + std::to_string(label) + " is empty");
    laws_[label] = std::move(law);
}

const std::shared_ptr<const Material>& MaterialAssignment::shared_material(std::int64_t label) const {
    const auto it = laws_.find(label);
    if (it == laws_.end()) {
        std::string known;
        for (const auto& kv : laws_) known += (known.empty() ? "" : ", ") + std::to_string(kv.first);
        throw InputError("no material assigned to label " + std::to_string(label) + " (assigned labels: " +
                         (known.empty() ? "none" : known) + ")");
    }
    return it->second;
}

std::vector<std::int64_t> MaterialAssignment::labels() const {
    std::vector<std::int64_t> out;
    for (const auto& kv : laws_) out.push_back(kv.first);
    return out;
}

double MaterialAssignment::max_shear_modulus() const {
    double m = 0.0;
    for (const auto& kv : laws_) m = std::max(m, kv.second->shear_modulus());
    return m;
}

double MaterialAssignment::max_bulk_modulus() const {
    double m = 0.0;
    for (const auto& kv : laws_) m = std::max(m, kv.second->bulk_modulus());
    return m;
}

void MaterialAssignment::check_points(const std::int64_t* labels, Index n, const double* N,
                                      const double* alpha) const {
    const Material* last = nullptr;
    std::int64_t last_label = 0;
    for (Index p = 0; p < n; ++p) {
        if (!last || labels[p] != last_label) {
            last = &material(labels[p]);
            last_label = labels[p];
        }
        if (last->uses_fibre() && !N)
            throw InputError("label " + std::to_string(labels[p]) + " uses law '" + last->law() +
                             "', which needs fibres: a fibre direction per point (N x 3 array)");
        const Vec3 n3 = N ? Vec3(N[3 * p], N[3 * p + 1], N[3 * p + 2]) : Vec3::Zero();
        check_material_point(Mat3::Identity(), n3, alpha ? alpha[p] : 0.0, last->uses_fibre(), p);
    }
}

void MaterialAssignment::evaluate(const std::int64_t* labels, const PointArrays& in, const ResponseArrays& out,
                                  int threads) const {
    if (in.n > 0 && (!labels || !in.F)) throw InputError("labels and F arrays are required");
    // Resolve every label first (serial, cheap), so a missing label is reported
    // before any work and the parallel loop only sees valid laws.
    std::vector<const Material*> law(static_cast<std::size_t>(in.n));
    const Material* last = nullptr;
    std::int64_t last_label = 0;
    for (Index p = 0; p < in.n; ++p) {
        if (!last || labels[p] != last_label) {
            last = &material(labels[p]);
            last_label = labels[p];
        }
        if (last->uses_fibre() && !in.N)
            throw InputError("label " + std::to_string(labels[p]) + " uses law '" + last->law() +
                             "', which needs fibres: a fibre direction per point (N x 3 array)");
        law[static_cast<std::size_t>(p)] = last;
    }
    parallel_points(in.n, threads, [&](Index p, MaterialResponse& r) {
        evaluate_one(*law[static_cast<std::size_t>(p)], in, out, p, r);
    });
}

}  // namespace myoscale::mechanics
