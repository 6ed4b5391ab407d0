// The one interface shared by every hyperelastic law (SPEC.md §6, DESIGN.md
// "Materials"): F, the reference fibre direction N and the activation α in;
// first Piola stress P, tangent A = dP/dF, S, Cauchy σ and the energy W out.
//
// Units: stresses and moduli in N/cm² (SPEC.md §0). Storage: kinematics.hpp.
//
// Input checks (each throws a typed error naming the point):
//  * non-finite F, N or α                  -> InputError
//  * det F <= 0                            -> InvertedConfigurationError (a Newton
//                                             loop catches it and cuts its step)
//  * |N| == 0 (laws that use the fibre)    -> InputError; other N are normalised
//  * α outside [0, 1]                      -> InputError
//  * det F or an output (P, S, σ, W, A) not finite (overflow, e.g. |F| ~ 1e120)
//                                          -> NumericalError naming the point
// The array loop polls for interrupts (Ctrl-C) between blocks of points and
// throws Interrupted after the parallel region.
#pragma once

#include <cstdint>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "myoscale/core/errors.hpp"
#include "myoscale/core/parameters.hpp"
#include "myoscale/core/types.hpp"
#include "myoscale/mechanics/kinematics.hpp"

namespace myoscale::mechanics {

/// Parameter values of a law by name, in the units of its table.
using myoscale::ParameterValues;

/// Everything one material point returns.
struct MaterialResponse {
    Mat3 P = Mat3::Zero();      ///< first Piola-Kirchhoff stress P = F S
    Mat3 S = Mat3::Zero();      ///< second Piola-Kirchhoff stress
    Mat3 sigma = Mat3::Zero();  ///< Cauchy stress J⁻¹ F S Fᵀ
    double W = 0.0;             ///< strain energy density
    Tensor4 A;                  ///< A_iJkL = dP_iJ/dF_kL (filled only if requested)
};

/// Base of every law. Each law is one small class (materials/<law>.hpp).
class Material {
public:
    virtual ~Material() = default;

    /// Registry name of the law, e.g. "reduced_polynomial".
    virtual std::string law() const = 0;
    /// The parameter values the law was built with (registry names and units).
    virtual ParameterValues parameters() const = 0;
    /// Does the response depend on the fibre direction N?
    virtual bool uses_fibre() const { return false; }
    /// Does the response depend on the activation α?
    virtual bool uses_activation() const { return false; }
    /// Small-strain shear modulus μ (N/cm²); for anisotropic laws the largest one.
    virtual double shear_modulus() const = 0;
    /// Small-strain bulk modulus K (N/cm²) of the volumetric term.
    virtual double bulk_modulus() const = 0;

    /// Checked evaluation at one point (throws as listed at the top of this file).
    void evaluate(const Mat3& F, const Vec3& N, double alpha, MaterialResponse& out, bool tangent = true) const;

    /// Evaluation with prepared kinematics (F already checked, N unit). Laws implement this.
    virtual void evaluate_kinematics(const Kinematics& k, double alpha, MaterialResponse& out,
                                     bool tangent) const = 0;
};

/// Checks one point's input; returns the unit fibre (zero vector if the law uses none).
/// `point` is used in the messages (negative: no index).
Vec3 check_material_point(const Mat3& F, const Vec3& N, double alpha, bool uses_fibre, Index point = -1);

/// NumericalError (naming the point and the output) unless every output of r is
/// finite; the tangent only if `tangent`.
void check_material_response(const MaterialResponse& r, bool tangent, Index point = -1);

/// Arrays of points (row-major, contiguous): F is n x 9, N is n x 3 (may be null:
/// no fibres), alpha has n entries (may be null: α = 0).
struct PointArrays {
    const double* F = nullptr;
    const double* N = nullptr;
    const double* alpha = nullptr;
    Index n = 0;
};

/// Output arrays; any may be null (not wanted). P, S, sigma: n x 9; A: n x 81; W: n.
struct ResponseArrays {
    double* P = nullptr;
    double* S = nullptr;
    double* sigma = nullptr;
    double* W = nullptr;
    double* A = nullptr;
};

/// Evaluate one law over all points (OpenMP parallel when available). On bad
/// input nothing partial is trusted: the error of the lowest failing point is thrown.
/// threads <= 0: the OpenMP default; 1: serial (per-core benchmarks); capped at max_threads().
void evaluate_points(const Material& law, const PointArrays& in, const ResponseArrays& out, int threads = 0);

/// Per-node material choice through labels (label -> law).
class MaterialAssignment {
public:
    /// Assign (or replace) the law of one label.
    void assign(std::int64_t label, std::shared_ptr<const Material> law);
    /// The law of a label; InputError if the label has none.
    const Material& material(std::int64_t label) const { return *shared_material(label); }
    /// The same, sharing ownership.
    const std::shared_ptr<const Material>& shared_material(std::int64_t label) const;
    bool has(std::int64_t label) const { return laws_.count(label) > 0; }
    /// Labels in increasing order.
    std::vector<std::int64_t> labels() const;
    /// Largest small-strain shear / bulk modulus over the assigned laws (penalty defaults).
    double max_shear_modulus() const;
    double max_bulk_modulus() const;
    /// Check per-point inputs without evaluating (what evaluate() would refuse):
    /// every label has a law, fibre laws get a finite non-zero fibre, the
    /// activation is finite and in [0, 1]. N (n x 3) and alpha (n) may be null.
    /// The one place these checks live; models call it when they are built.
    void check_points(const std::int64_t* labels, Index n, const double* N, const double* alpha) const;
    /// Evaluate every point with the law of its label (labels has in.n entries).
    void evaluate(const std::int64_t* labels, const PointArrays& in, const ResponseArrays& out, int threads = 0) const;

private:
    std::map<std::int64_t, std::shared_ptr<const Material>> laws_;
};

}  // namespace myoscale::mechanics
