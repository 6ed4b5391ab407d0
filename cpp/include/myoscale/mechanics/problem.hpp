// The mechanics problem as a sum of terms (SPEC.md §8; issue 12).
//
// A MechanicsProblem owns the discretization (SCNI model: smoothed gradients,
// cell volumes, labels, fibres; the materials; the activation field) and a
// list of terms. Each term adds its part to the residual R and the tangent K
// at a state u and a point of the load path, and declares which nodes it
// couples (its sparsity). Newton sees one operator:
//
//   R(u; λ, α) = sum over terms,   K = dR/du,
//
// with λ the load factor (dead loads, follower pressures and prescribed
// displacements scale with it) and α the activation per cell (the internal
// force term reads it). The terms of this file:
//
//   InternalForceTerm   R_iI = sum_L P_iJ(F~_L; α_L) b~_JI V_L               (assembly.hpp)
//   PenaltyTerm         Dirichlet penalty, its reaction sets                  (boundary.hpp)
//   DeadLoadTerm        R -= λ f  (tractions, body and nodal forces at full load)
//   FollowerPressureTerm R += λ p cof(F) N dA0 (non-symmetric tangent)       (pressure.hpp)
//   SpringTerm          linear springs to ground at points x_B:
//                       R_iI += k_Bi Psi_I(x_B) u^h_i(x_B),  K_iIkK += k_Bi Psi_I Psi_K δ_ik
//                       (an extension: elastic supports; not scaled by λ, it is a stiffness)
//
// A new kind of load or constraint is a new Term: it implements coupling()
// (the CSR rows whose columns it couples: TangentPattern), add() and, if it
// restrains rigid-body motion, restraints(). The terms add in the order they
// were added (floating-point sums in a fixed order: results do not depend on
// the thread count). A term that writes a tangent entry outside the pattern it
// declared gets a myoscale::Error naming the term (every build, not only
// debug: TangentPattern::offset checks each write).
//
// The activation is a field of the problem, settable between solves without
// rebuilding the discretization or the pattern (set_activation: per node, mapped
// to the cells through cell_node when cells are sub-cells).
#pragma once
#include <cstdint>
#include <memory>
#include <string>
#include <vector>
#include "myoscale/core/types.hpp"
#include "myoscale/meshfree/csr.hpp"
#include "myoscale/mechanics/assembly.hpp"
#include "myoscale/mechanics/boundary.hpp"
#include "myoscale/mechanics/pressure.hpp"

namespace myoscale::mechanics {

/// Where on the load path the system is evaluated.
struct LoadPoint {
    double load = 1.0;                               ///< λ: loads and prescribed displacements
    const std::vector<double>* activation = nullptr; ///< α per cell (clamped to [0, 1]); null: α = 0
};

/// Residual R (and tangent K if wanted) and the forces the convergence test needs.
struct SystemState {
    VectorXd R, f_pen;
    VectorXd f_ext;      ///< external force at (u, λ): λ f + follower pressure force
    SparseMatrixCSC K;
    double energy = 0.0;
    /// Input: also assemble K_spd, the tangent with every cell's material tangent projected onto
    /// its positive semidefinite part (assembly.hpp; issue 15). The other terms add as to K.
    bool projected = false;
    SparseMatrixCSC K_spd;
    Index projected_cells = 0;  ///< cells whose material tangent had a negative eigenvalue
};

/// Points that hold the body against rigid-body motion (rigid-mode check before factorizing).
struct Restraint {
    const std::vector<double>* points = nullptr;         ///< n x 3
    const std::vector<std::uint8_t>* mask = nullptr;     ///< n x 3, 1 = component restrained
    const std::vector<double>* weights = nullptr;        ///< n (area x penalty, or stiffness)
};

/// Throws SolverError naming the rigid-body modes no restraint holds.
void check_rigid_body_modes(const std::vector<Restraint>& restraints, double rel_tol = 1e-9);

class Term {
public:
    virtual ~Term() = default;
    /// Kind and name, for messages ("penalty 'left'").
    virtual std::string describe() const = 0;
    /// CSR rows whose columns this term couples in K (empty: no tangent entries).
    virtual std::vector<const meshfree::CsrRows*> coupling() const { return {}; }
    /// False when the tangent is not symmetric (the "auto" linear solver then uses LU).
    virtual bool symmetric() const { return true; }
    /// Shapes, finiteness, index ranges against n_nodes.
    virtual void validate(Index n_nodes) const = 0;
    /// Add to s.R (and s.K when tangent; s.K carries `pattern`), s.f_ext and s.f_pen.
    virtual void add(const VectorXd& u, const LoadPoint& at, const TangentPattern& pattern, bool tangent,
                     SystemState& s, int threads) const = 0;
    virtual std::vector<Restraint> restraints() const { return {}; }
    /// Bytes of the term's data, hashed into the problem's fingerprint (checkpoints).
    virtual void fingerprint(std::uint64_t& h) const = 0;
};

/// Internal forces of the materials over the SCNI cells (first term of every problem).
class InternalForceTerm final : public Term {
public:
    InternalForceTerm(const ScniModel& model, const MaterialAssignment& materials)
        : model_(model), materials_(materials) {}
    std::string describe() const override { return "internal forces"; }
    std::vector<const meshfree::CsrRows*> coupling() const override { return {&model_.gradients}; }
    void validate(Index) const override {}
    void add(const VectorXd& u, const LoadPoint& at, const TangentPattern& pattern, bool tangent, SystemState& s,
             int threads) const override;
    void fingerprint(std::uint64_t&) const override {}  // the problem hashes the discretization

private:
    const ScniModel& model_;
    const MaterialAssignment& materials_;
};

class PenaltyTerm final : public Term {
public:
    /// sets: named point sets (indices into bc's points) whose reactions are recorded.
    PenaltyTerm(PenaltyBoundary bc, std::vector<std::string> set_names, std::vector<std::vector<std::int64_t>> sets);
    std::string describe() const override { return "penalty boundary conditions"; }
    std::vector<const meshfree::CsrRows*> coupling() const override { return {&bc_.psi}; }
    void validate(Index n_nodes) const override;
    void add(const VectorXd& u, const LoadPoint& at, const TangentPattern& pattern, bool tangent, SystemState& s,
             int threads) const override;
    std::vector<Restraint> restraints() const override;
    void fingerprint(std::uint64_t& h) const override;
    const PenaltyBoundary& boundary() const { return bc_; }
    const std::vector<std::string>& set_names() const { return names_; }
    const std::vector<std::vector<std::int64_t>>& sets() const { return sets_; }

private:
    PenaltyBoundary bc_;
    std::vector<std::string> names_;
    std::vector<std::vector<std::int64_t>> sets_;
    std::vector<double> weights_;  ///< β A_B (rigid-mode check)
};

/// Dead loads: R -= λ f, f (3 n_nodes) the full-load nodal force.
class DeadLoadTerm final : public Term {
public:
    explicit DeadLoadTerm(VectorXd f, std::string name = "dead loads") : f_(std::move(f)), name_(std::move(name)) {}
    std::string describe() const override { return name_; }
    void validate(Index n_nodes) const override;
    void add(const VectorXd& u, const LoadPoint& at, const TangentPattern& pattern, bool tangent, SystemState& s,
             int threads) const override;
    void fingerprint(std::uint64_t& h) const override;
    const VectorXd& force() const { return f_; }

private:
    VectorXd f_;
    std::string name_;
};

class FollowerPressureTerm final : public Term {
public:
    explicit FollowerPressureTerm(PressureLoad load) : load_(std::move(load)) {}
    std::string describe() const override { return "follower pressure"; }
    std::vector<const meshfree::CsrRows*> coupling() const override { return {&load_.shape}; }
    bool symmetric() const override { return false; }
    void validate(Index n_nodes) const override { mechanics::validate(load_, n_nodes); }
    void add(const VectorXd& u, const LoadPoint& at, const TangentPattern& pattern, bool tangent, SystemState& s,
             int threads) const override;
    void fingerprint(std::uint64_t& h) const override;
    const PressureLoad& load() const { return load_; }

private:
    PressureLoad load_;
};

/// Linear springs to ground at points x_B (Psi rows, width 1): stiffness k_Bi (N/cm) per component.
class SpringTerm final : public Term {
public:
    SpringTerm(meshfree::CsrRows psi, std::vector<double> points, std::vector<double> stiffness);
    std::string describe() const override { return "springs to ground"; }
    std::vector<const meshfree::CsrRows*> coupling() const override { return {&psi_}; }
    void validate(Index n_nodes) const override;
    void add(const VectorXd& u, const LoadPoint& at, const TangentPattern& pattern, bool tangent, SystemState& s,
             int threads) const override;
    std::vector<Restraint> restraints() const override;
    void fingerprint(std::uint64_t& h) const override;

private:
    meshfree::CsrRows psi_;
    std::vector<double> points_, k_, weights_;
    std::vector<std::uint8_t> mask_;
};

/// The discretization and its terms; see the top of this file.
class MechanicsProblem {
public:
    /// cell_node: node of each cell (empty when cells are nodes). The internal force term is added.
    MechanicsProblem(ScniModel model, MaterialAssignment materials, std::vector<std::int64_t> cell_node = {});
    MechanicsProblem(const MechanicsProblem&) = delete;
    MechanicsProblem& operator=(const MechanicsProblem&) = delete;

    const ScniModel& model() const { return model_; }
    const MaterialAssignment& materials() const { return materials_; }
    Index n_nodes() const { return model_.n_nodes(); }
    Index n_cells() const { return model_.n_cells(); }

    /// Append a term (validated against the discretization); the pattern is rebuilt on next use.
    void add_term(std::shared_ptr<const Term> term);
    /// Remove every term but the internal forces.
    void clear_terms();
    const std::vector<std::shared_ptr<const Term>>& terms() const { return terms_; }
    std::vector<const PenaltyTerm*> penalty_terms() const;
    bool symmetric() const;

    /// Activation per node (n_nodes, in [0, 1]) or empty (α = 0): mapped to the cells.
    void set_activation(const std::vector<double>& per_node);
    /// α per cell (empty: none); the full-load field a plain solve ramps with λ.
    const std::vector<double>& activation() const { return model_.activation; }
    /// Per-node values -> per-cell (through cell_node), checked: finite, in [0, 1], length n_nodes.
    std::vector<double> cell_activation(const std::vector<double>& per_node, const std::string& what) const;

    const TangentPattern& pattern() const;
    /// R, K (if tangent), f_ext, f_pen at (u, at). Throws NumericalError on non-finite results.
    void assemble(const VectorXd& u, const LoadPoint& at, bool tangent, SystemState& out, int threads = 0) const;
    void check_rigid_body_modes() const;
    /// Reactions of every penalty term's sets at (u, λ): sets x 3, in term order.
    std::vector<double> reactions(const VectorXd& u, double load) const;
    std::vector<std::string> reaction_names() const;
    /// Hash of the discretization, materials' labels and terms (not of the activation).
    std::uint64_t fingerprint() const;

private:
    ScniModel model_;
    MaterialAssignment materials_;
    std::vector<std::int64_t> cell_node_;
    std::vector<std::shared_ptr<const Term>> terms_;
    mutable std::unique_ptr<TangentPattern> pattern_;
    std::uint64_t base_hash_ = 0;
};

/// FNV-1a over raw bytes (checkpoint fingerprints).
void hash_bytes(std::uint64_t& h, const void* data, std::size_t n);
template <class T>
void hash_vector(std::uint64_t& h, const std::vector<T>& v) {
    const std::uint64_t n = v.size();
    hash_bytes(h, &n, sizeof n);
    if (!v.empty()) hash_bytes(h, v.data(), v.size() * sizeof(T));
}

// -- builders: quadrature and gradient clean-up done in C++ ------------------------------------

/// Drop smoothed-gradient entries whose three components are all <= drop_tol x the row's largest
/// |component| (round-off: exactly zero in exact arithmetic by symmetry of the cell faces; they
/// would only widen the tangent's coupling and its factor).
meshfree::CsrRows drop_small_gradients(const meshfree::CsrRows& g, double drop_tol);

/// Nodal force of a load per area / volume at quadrature points: f_I = sum_q Psi_I(x_q) w_q t_q
/// (psi: Q x n_nodes, width 1; weights Q; values Q x 3), summed in point order; 3 n_nodes.
VectorXd point_loads(const meshfree::CsrRows& psi, const std::vector<double>& weights,
                     const std::vector<double>& values);

}  // namespace myoscale::mechanics
