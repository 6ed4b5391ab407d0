// Reproducing-kernel (RK) shape functions and their gradients at arbitrary
// points (SPEC.md §7.2, dissertation eqs 5.1-5.10), returned as CSR matrices.
//
//   M(x)      = sum_I H(x - x_I) H^T(x - x_I) Phi_a(x - x_I)
//   Psi_I(x)  = H^T(0) M^-1(x) H(x - x_I) Phi_a(x - x_I)
//   Psi_I,i   = b_,i^T H Phi + b^T H_,i Phi + b^T H Phi_,i,
//   with b = M^-1 H(0) and b_,i = -M^-1 M_,i b   ((M^-1)_,i = -M^-1 M_,i M^-1)
//
// M is factorised (Cholesky, Eigen::LLT) and never inverted; 1 + dim solves
// per point. The basis is written in coordinates scaled by the mean support
// size per direction, xi = (x - x_I) / h: Psi is invariant under this scaling
// (H(0) = e_0 is unchanged), and it keeps M's condition number independent of
// the physical units, so one reciprocal-condition threshold fits every model.
#pragma once

#include <array>
#include <string>
#include <vector>

#include "myoscale/core/types.hpp"
#include "myoscale/meshfree/csr.hpp"
#include "myoscale/meshfree/kernel.hpp"
#include "myoscale/meshfree/neighbors.hpp"

namespace myoscale::meshfree {

enum class BasisOrder { Linear, Quadratic };

/// Number of monomials of the complete basis (SPEC.md §7.2, eq 5.6).
inline int basis_size(int dim, BasisOrder order) {
    return order == BasisOrder::Linear ? 1 + dim : 1 + dim + dim * (dim + 1) / 2;
}

struct RKParameters {
    KernelKind kernel = KernelKind::CubicBSpline;   ///< SPEC.md §7.1
    SupportShape support = SupportShape::Box;       ///< box: default for pixel grids
    BasisOrder basis = BasisOrder::Linear;          ///< SPEC.md §7.2 default
    /// Smallest accepted reciprocal condition number of the scaled moment
    /// matrix (1-norm estimate). Below it the point is reported as not covered
    /// well enough; the remedy is a larger support (dilation).
    double rcond_min = 1e-10;
};

/// Range check (rcond_min in [0, 1)); InputError naming the field.
void validate(const RKParameters& p);

/// Nodes, their support sizes and the neighbour grid: everything needed to
/// evaluate Psi at any point. Immutable after construction.
class ReproducingKernel {
public:
    /// nodes, support: n x dim row-major; support(I, i) = a_Ii > 0 (for radial
    /// supports only column 0 is used).
    ReproducingKernel(const double* nodes, const double* support, Index n, int dim, const RKParameters& p);

    /// Psi (width 1) or Psi and grad Psi (width 1 + dim: Psi, dPsi/dx_1, ...)
    /// at each of the n_points points (row-major n_points x dim).
    /// Rows in the order of the points, entries interleaved (values[e * width + c]).
    CsrRows evaluate(const double* points, Index n_points, bool gradients, int threads = 1) const;

    /// The same matrix in final form for SciPy (int32 indices, one value array per
    /// component): what the Python layer takes without conversion.
    CsrPlanes evaluate_planes(const double* points, Index n_points, bool gradients, int threads = 1) const;

    int dim() const { return dim_; }
    Index n_nodes() const { return n_; }
    const RKParameters& parameters() const { return p_; }
    const std::vector<double>& nodes() const { return nodes_; }
    const std::vector<double>& support() const { return support_; }
    const NodeGrid& grid() const { return grid_; }
    const std::array<double, 3>& basis_scale() const { return scale_; }

private:
    int dim_;
    Index n_;
    RKParameters p_;
    std::vector<double> nodes_, support_;
    std::array<double, 3> scale_{{1.0, 1.0, 1.0}};
    std::vector<double> reach_;  ///< n x dim search half-widths (support sizes per direction)
    NodeGrid grid_;
};

/// Describe point x (dim coordinates) for error messages: "point 7 at (0.1, 0.2)".
std::string describe_point(const char* what, Index id, const double* x, int dim);

}  // namespace myoscale::meshfree
