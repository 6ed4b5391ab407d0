// Total-Lagrangian Galerkin assembly over SCNI integration cells (SPEC.md §8,
// dissertation eqs 5.17-5.20), nodal quadrature with the smoothed gradient of
// §7.3:
//
//   F~_L   = I + sum_I u_I (x) b~_I(x_L)                       (§7.3)
//   R_iI   = sum_L P_iJ(F~_L) b~_JI(x_L) V_L                    (§8, internal part)
//   K_iIkK = sum_L b~_JI(x_L) A_iJkL(F~_L) b~_LK(x_L) V_L        (§8, eq 5.20 for A)
//
// Unknown 3I + i is component i of node I (the linear_solvers convention).
// Materials are chosen per cell (= node) through labels (MaterialAssignment);
// the material evaluation is OpenMP-parallel, the scatter into the fixed
// sparsity pattern is serial (it is a small part of the time).
//
// The SPD Newton matrix (issue 15; an extension, not in SPEC.md): per cell the material
// tangent A, a symmetric 9x9 in the index pairs r = (iJ) = 3i + J, c = (kL) = 3k + L,
// is replaced by its positive semidefinite part A+ = A - sum_{λ_m < 0} λ_m v_m v_m^T
// (symmetric eigen-decomposition of (A + A^T)/2, negative eigenvalues clamped to 0;
// eigenvalues above -1e-12 max|λ| count as round-off and are kept). Assembled like the
// exact tangent, K+ = K + sum_L b (A+ - A) b V_L: where every A is PSD, K+ = K bit for bit
// (the correction is exactly zero); with penalty constraints that remove the rigid modes
// K+ is positive definite, so Cholesky always applies (the descending limb of the fibre
// force-length curve and compressive instabilities make K itself indefinite).
#pragma once
#include <cstdint>
#include <vector>
#include "myoscale/core/errors.hpp"
#include "myoscale/core/types.hpp"
#include "myoscale/meshfree/csr.hpp"
#include "myoscale/mechanics/materials/material.hpp"

namespace myoscale::mechanics {

/// Everything the bulk integral needs, one entry per SCNI cell L (= node L).
struct ScniModel {
    meshfree::CsrRows gradients;        ///< b~_I(x_L): n_cells x n_nodes, width 3
    std::vector<double> volumes;        ///< V_L (cm^3)
    std::vector<std::int64_t> labels;   ///< material label of each cell
    std::vector<double> fibres;         ///< n_cells x 3 reference fibre directions, or empty
    std::vector<double> activation;     ///< α of each cell (the field a plain solve ramps), or empty (α = 0)
    Index n_nodes() const { return gradients.n_cols; }
    Index n_cells() const { return gradients.n_rows; }
};

/// Shapes, finiteness, volumes > 0, every label assigned, fibres where a law needs them.
void validate(const ScniModel& model, const MaterialAssignment& materials);

/// F~_L for every cell, n_cells x 9 row-major (F_iJ at 9L + 3i + J).
std::vector<double> smoothed_deformation_gradients(const meshfree::CsrRows& gradients, const VectorXd& u);

/// A term wrote a tangent entry outside the pattern it declared (a programming error of the term;
/// MechanicsProblem::assemble names the term).
struct PatternError : Error {
    using Error::Error;
};

/// The 3x3-block sparsity pattern of the tangent: nodes I, K are coupled when
/// they share a cell's gradient row, a penalty point's Psi row or a follower-pressure
/// point's row (Psi_I(x_q) rows x grad Psi_K(x_q) columns, pressure.hpp). Built once;
/// matrices are full (both triangles), compressed column storage.
class TangentPattern {
public:
    TangentPattern() = default;
    /// rows: CSR patterns whose rows couple all their columns (values ignored).
    TangentPattern(Index n_nodes, const std::vector<const meshfree::CsrRows*>& rows);
    Index n_nodes() const { return n_nodes_; }
    /// A zero matrix with the pattern (3 n_nodes square).
    SparseMatrixCSC zero_matrix() const;
    /// Offset in the value array of entry (row 3I + i, column 3K + k).
    Index offset(Index I, int i, Index K, int k) const;
    /// Position of node I in node K's sorted neighbour list (-1 if absent).
    Index neighbour_position(Index K, Index I) const;
    /// The p-th (sorted) neighbour of node K.
    Index neighbour(Index K, Index p) const { return static_cast<Index>(adj_idx_[adj_ptr_[K] + p]); }
    /// Number of neighbours of node K (itself included).
    Index degree(Index K) const { return static_cast<Index>(adj_ptr_[K + 1] - adj_ptr_[K]); }
    /// Offset of node K's first column (3K) in the value array; column 3K + k starts
    /// 3 k degree(K) later, and neighbour p's block rows 3p .. 3p + 2 within it.
    Index column_start(Index K) const { return 9 * static_cast<Index>(adj_ptr_[K]); }
    Index nnz() const { return 9 * static_cast<Index>(adj_idx_.size()); }

private:
    Index n_nodes_ = 0;
    std::vector<std::int64_t> adj_ptr_, adj_idx_;
};

/// Internal force R (3 n_nodes) and, if K != nullptr, the tangent added into K
/// (which must carry `pattern`). Energy sum_L W V_L is returned. alpha_scale
/// multiplies the cells' activation (load stepping of α). Throws
/// InvertedConfigurationError when det F~_L <= 0 at some cell.
double assemble_internal(const ScniModel& model, const MaterialAssignment& materials, const VectorXd& u,
                         double alpha_scale, const TangentPattern& pattern, VectorXd& R, SparseMatrixCSC* K,
                         int threads = 0);
/// The same with the activation of every cell given (n_cells, clamped to [0, 1]; null: α = 0);
/// model.activation is not read.
double assemble_internal(const ScniModel& model, const MaterialAssignment& materials, const VectorXd& u,
                         const std::vector<double>* alpha, const TangentPattern& pattern, VectorXd& R,
                         SparseMatrixCSC* K, int threads = 0);

/// As above, and, when K_delta != nullptr (a matrix carrying `pattern`), the correction
/// sum_L b (A+_L - A_L) b V_L of the PSD projection added into K_delta (see the top of this
/// file); *projected_cells (if given) counts the cells whose A had a negative eigenvalue.
double assemble_internal(const ScniModel& model, const MaterialAssignment& materials, const VectorXd& u,
                         const std::vector<double>* alpha, const TangentPattern& pattern, VectorXd& R,
                         SparseMatrixCSC* K, SparseMatrixCSC* K_delta, Index* projected_cells, int threads = 0);

/// A+ - A for one cell's 9x9 tangent (row-major, 81 values) into D; false (D untouched)
/// when A is already positive semidefinite to round-off.
bool psd_correction(const double* A, double* D);

/// Cauchy stress σ(F~_L) per cell (n_cells x 9), for output.
std::vector<double> cell_cauchy_stress(const ScniModel& model, const MaterialAssignment& materials,
                                       const VectorXd& u, double alpha_scale, int threads = 0);
std::vector<double> cell_cauchy_stress(const ScniModel& model, const MaterialAssignment& materials,
                                       const VectorXd& u, const std::vector<double>* alpha, int threads = 0);

/// α_scale x model.activation per cell (the ramp of a plain solve), empty when there is none.
std::vector<double> scaled_activation(const ScniModel& model, double alpha_scale);

}  // namespace myoscale::mechanics
