// Volumetric treatment for SCNI with sub-cells (issue 16; an extension of SPEC.md §7.3/§8 in the
// spirit of F-bar / B-bar; not in the dissertation).
//
// With sub-cells every sub-cell L of a node's smoothing cell c is a quadrature point of the full
// energy, so each adds a volumetric constraint J_L ≈ 1: at K/μ >> 1 that over-constrains thin
// bending (locking, issue 16: the NL-3 geometry at K = 10^4 is 8-9 % too stiff). Here the
// dilatation comes from the whole cell instead. For a decoupled law W = W̄(Ī1, Ī2, Ī4) + U(J),
// U = (K/2)(J − 1)² (SPEC.md §6.2), the energy becomes
//
//   Π = Σ_L V_L W̄(F~_L) + Σ_c V_c U_c(J̄_c),   J̄_c = det F̄_c,   F̄_c = I + Σ_I u_I ⊗ b̄_I(c),
//   b̄_I(c) = Σ_{L ∈ c} V_L b~_I(x_L) / V_c,   V_c = Σ_{L ∈ c} V_L,   K_c = Σ_{L ∈ c} V_L K_L / V_c
//
// (F̄_c is the volume average of the sub-cells' F~_L: linear in u, exact for linear u). The
// internal force term keeps evaluating the full laws at the sub-cells; this term adds the
// difference, Σ_c V_c U_c(J̄_c) − Σ_L V_L U_L(J~_L), its residual and its tangent:
//
//   R_iI  += Σ_rows w_r U'(J_r) c^I_i(r),          c^I_i = cof(F_r)_iJ b_JI(r)  (= ∂J_r/∂u_iI)
//   K_iIkK += Σ_rows w_r K_r [(2 − 1/J_r) c^I_i c^K_k − ((J_r − 1)/J_r) c^K_i c^I_k]
//
// over the rows r = the coarse cells (w = V_c, b = b̄) and the sub-cells (w = −V_L, b = b~), from
// A_vol = U'' cof⊗cof + U' ∂cof/∂F, ∂cof_iJ/∂F_kL = (cof_iJ cof_kL − cof_iL cof_kJ)/J. The tangent
// is symmetric. With one sub-cell per cell both sums are the same and the term is zero (MechanicsModel
// does not add it then: the one-point results stay bit for bit what they were).
//
// SPD Newton matrix (SystemState::projected; issue 15): K+ must be the PSD part of the isochoric
// sub-cell tangents plus a PSD coarse term. The internal force term projected the full A_L; this
// term replaces, per sub-cell, that correction D(A_L) by D(A_L − A_vol,L) (the isochoric part's
// own projection, materials re-evaluated only in this mode), and keeps of the coarse term only
// U''(J̄) ∂J̄ ⊗ ∂J̄ (PSD for K > 0; U'(J̄) ∂²J̄ is indefinite, its eigenvalues come in ± pairs, and is
// dropped). So K+ = Σ_L b (A_L − A_vol,L)+ b V_L + Σ_c V_c K_c ∂J̄ ⊗ ∂J̄: positive semidefinite.
//
// Laws: every law with the decoupled split (DecoupledMaterial: mooney_rivlin, reduced_polynomial,
// blemker_muscle, muscle_matrix, asymmetric_ct); others are refused (InputError naming the ones
// that support it).
//
// Memory: the coarse rows (the union of the sub-cells' gradient rows per node: at most the sub-cell
// rows' nnz x 4 doubles) plus 3 doubles per row entry during assembly.
//
// Stress output: volumetric_pressure_shift gives, per sub-cell, U'_c(J̄_c) − U'_L(J~_L), the change of
// the Cauchy stress's mean part (σ_vol = U'(J) I for a decoupled law) the treatment implies.
#pragma once
#include <cstdint>
#include <string>
#include <vector>

#include "myoscale/mechanics/problem.hpp"

namespace myoscale::mechanics {

/// Registry names of the laws with a volumetric split (the ones the treatment supports).
std::vector<std::string> volumetric_split_laws();

/// The coarse-cell dilatation term (see the top of this file).
class VolumetricTerm final : public Term {
public:
    /// cell_node: node of each sub-cell (n_cells entries, each node that owns cells is a coarse cell).
    /// InputError when a label's law has no volumetric split (naming the laws that have one).
    VolumetricTerm(const ScniModel& model, const MaterialAssignment& materials, std::vector<std::int64_t> cell_node);
    std::string describe() const override { return "volumetric (coarse-cell dilatation)"; }
    std::vector<const meshfree::CsrRows*> coupling() const override { return {&coarse_}; }
    void validate(Index n_nodes) const override;
    void add(const VectorXd& u, const LoadPoint& at, const TangentPattern& pattern, bool tangent, SystemState& s,
             int threads) const override;
    void fingerprint(std::uint64_t& h) const override;

    /// Per sub-cell: U'_c(J̄_c) − U'_L(J~_L) (N/cm²), the shift of the mean Cauchy stress.
    std::vector<double> pressure_shift(const VectorXd& u) const;
    /// J̄ per coarse row and the node of each coarse row.
    std::vector<double> coarse_dilatation(const VectorXd& u) const;
    const std::vector<std::int64_t>& coarse_node() const { return coarse_node_; }
    const meshfree::CsrRows& coarse_rows() const { return coarse_; }

    /// Column node -> the (entry, row) pairs of a CSR's entries that hold it (the column-major scatter).
    struct ColumnIncidence {
        std::vector<std::int64_t> ptr, entry, row;
    };

private:
    void subcell_projection(const VectorXd& u, const LoadPoint& at, const TangentPattern& pattern, SystemState& s,
                            int threads) const;
    const ScniModel& model_;
    const MaterialAssignment& materials_;
    std::vector<std::int64_t> cell_node_;
    meshfree::CsrRows coarse_;               ///< b̄_I(c): one row per node owning cells, width 3
    std::vector<std::int64_t> coarse_node_;  ///< node of each coarse row
    std::vector<std::int64_t> cell_coarse_;  ///< coarse row of each sub-cell
    std::vector<double> coarse_volume_, coarse_K_, cell_K_;
    ColumnIncidence inc_[2];                 ///< of the coarse rows and of the sub-cell rows
};

}  // namespace myoscale::mechanics
