// The mechanics problem as a sum of terms (SPEC.md §8); see problem.hpp.
#include "myoscale/mechanics/problem.hpp"

#include <algorithm>
#include <cmath>
#include <cstring>

#include "myoscale/core/errors.hpp"
#include "myoscale/core/validate.hpp"
#include <Eigen/Eigenvalues>

namespace myoscale::mechanics {

void hash_bytes(std::uint64_t& h, const void* data, std::size_t n) {
    const auto* p = static_cast<const unsigned char*>(data);
    for (std::size_t i = 0; i < n; ++i) {
        h ^= p[i];
        h *= 1099511628211ULL;
    }
}

namespace {

constexpr std::uint64_t kFnvOffset = 1469598103934665603ULL;

/// NumericalError naming the first node whose entry of v is not finite (an overflow of `what`).
void require_finite(const VectorXd& v, const std::string& what) {
    for (Index i = 0; i < v.size(); ++i)
        if (!std::isfinite(v[i]))
            throw NumericalError(what + " is not finite at node " + std::to_string(i / 3) + ", component " +
                                 std::to_string(i % 3) +
                                 " (overflow: loads or displacements too large for double precision)");
}

void hash_csr(std::uint64_t& h, const meshfree::CsrRows& c) {
    const std::int64_t dims[3] = {c.n_rows, c.n_cols, c.width};
    hash_bytes(h, dims, sizeof dims);
    hash_vector(h, c.indptr);
    hash_vector(h, c.indices);
    hash_vector(h, c.values);
}

void check_psi_rows(const meshfree::CsrRows& psi, Index n_points, Index n_nodes, const std::string& what) {
    if (psi.width != 1 || static_cast<Index>(psi.indptr.size()) != n_points + 1 || psi.indptr.front() != 0 ||
        psi.indptr.back() != psi.nnz() || static_cast<Index>(psi.values.size()) != psi.nnz())
        throw InputError(what + ": shape-function rows must be CSR with one row per point");
    for (auto c : psi.indices)
        if (c < 0 || c >= n_nodes) throw InputError(what + ": shape-function column index out of range");
    for (double v : psi.values)
        if (!std::isfinite(v)) throw InputError(what + ": shape functions contain non-finite values");
}

}  // namespace

// -- rigid-body modes ---------------------------------------------------------------------------

void check_rigid_body_modes(const std::vector<Restraint>& restraints, double rel_tol) {
    // RK reproduces linear fields, so a rigid mode's u^h(x_B) is the mode itself: the restraint
    // energy of mode combination c is c^T G c with G below.
    Vec3 lo = Vec3::Constant(1e300), hi = Vec3::Constant(-1e300);
    for (const auto& r : restraints)
        for (std::size_t B = 0; 3 * B < r.points->size(); ++B)
            for (int i = 0; i < 3; ++i) {
                lo[i] = std::min(lo[i], (*r.points)[3 * B + i]);
                hi[i] = std::max(hi[i], (*r.points)[3 * B + i]);
            }
    const Vec3 c = 0.5 * (lo + hi);
    const double size = std::max(1e-300, (hi - lo).maxCoeff());
    Eigen::Matrix<double, 6, 6> G = Eigen::Matrix<double, 6, 6>::Zero();
    double total = 0.0;
    for (const auto& r : restraints) {
        const auto& pts = *r.points;
        const auto& mask = *r.mask;
        const auto& w = *r.weights;
        for (std::size_t B = 0; B < w.size(); ++B) {
            const Vec3 x = (Vec3(pts[3 * B], pts[3 * B + 1], pts[3 * B + 2]) - c) / size;
            Eigen::Matrix<double, 3, 6> modes;
            modes.leftCols<3>().setIdentity();
            for (int a = 0; a < 3; ++a) modes.col(3 + a) = Vec3::Unit(a).cross(x);
            for (int i = 0; i < 3; ++i)
                if (mask[3 * B + i]) {
                    G += w[B] * modes.row(i).transpose() * modes.row(i);
                    total += w[B];
                }
        }
    }
    const char* names[6] = {"translation in x", "translation in y", "translation in z",
                            "rotation about x", "rotation about y", "rotation about z"};
    if (total <= 0.0)
        throw SolverError("no displacement is constrained: all six rigid-body modes are free; add Dirichlet "
                          "conditions (fixed, roller or prescribed) before solving");
    Eigen::SelfAdjointEigenSolver<Eigen::Matrix<double, 6, 6>> es(G);
    // the free subspace: eigenvectors of (numerically) zero energy; a unit mode is named when
    // most of it lies in that subspace
    std::vector<int> null;
    for (int m = 0; m < 6; ++m)
        if (es.eigenvalues()[m] <= rel_tol * total) null.push_back(m);
    std::string free;
    if (!null.empty()) {
        for (int e = 0; e < 6; ++e) {
            double w = 0.0;
            for (int m : null) w += es.eigenvectors()(e, m) * es.eigenvectors()(e, m);
            if (w > 0.5) free += (free.empty() ? "" : ", ") + std::string(names[e]);
        }
        if (free.empty()) free = std::to_string(null.size()) + " combination(s) of translations and rotations";
    }
    if (!free.empty())
        throw SolverError("the boundary conditions leave rigid-body modes free (" + free +
                          "): the tangent would be singular; constrain them (e.g. a roller plane normal to "
                          "each free translation, or a second constrained plane against rotation)");
}

void check_rigid_body_modes(const PenaltyBoundary& bc, double rel_tol) {
    check_rigid_body_modes({Restraint{&bc.points, &bc.mask, &bc.areas}}, rel_tol);
}

// -- terms --------------------------------------------------------------------------------------

void InternalForceTerm::add(const VectorXd& u, const LoadPoint& at, const TangentPattern& pattern, bool tangent,
                            SystemState& s, int threads) const {
    s.energy += assemble_internal(model_, materials_, u, at.activation, pattern, s.R, tangent ? &s.K : nullptr,
                                  (tangent && s.projected) ? &s.K_spd : nullptr, &s.projected_cells, threads);
    require_finite(s.R, "the internal force");
}

PenaltyTerm::PenaltyTerm(PenaltyBoundary bc, std::vector<std::string> set_names,
                         std::vector<std::vector<std::int64_t>> sets)
    : bc_(std::move(bc)), names_(std::move(set_names)), sets_(std::move(sets)) {
    if (names_.size() != sets_.size()) throw InputError("penalty term: one name per reaction set");
    weights_.resize(bc_.areas.size());
    for (std::size_t B = 0; B < weights_.size(); ++B) weights_[B] = bc_.areas[B];
}

void PenaltyTerm::validate(Index n_nodes) const {
    mechanics::validate(bc_, n_nodes);
    for (const auto& set : sets_)
        for (auto B : set)
            if (B < 0 || B >= bc_.n_points()) throw InputError("reaction set: boundary point index out of range");
}

void PenaltyTerm::add(const VectorXd& u, const LoadPoint& at, const TangentPattern& pattern, bool tangent,
                      SystemState& s, int) const {
    add_penalty(bc_, u, at.load, s.R, &s.f_pen, &pattern, tangent ? &s.K : nullptr);
    require_finite(s.f_pen, "the penalty (Dirichlet) force");
}

std::vector<Restraint> PenaltyTerm::restraints() const { return {{&bc_.points, &bc_.mask, &weights_}}; }

void PenaltyTerm::fingerprint(std::uint64_t& h) const {
    hash_csr(h, bc_.psi);
    hash_vector(h, bc_.points);
    hash_vector(h, bc_.areas);
    hash_vector(h, bc_.mask);
    hash_vector(h, bc_.g);
    hash_bytes(h, &bc_.beta, sizeof bc_.beta);
}

void DeadLoadTerm::validate(Index n_nodes) const {
    if (f_.size() != 3 * n_nodes) throw InputError(name_ + ": the force must have 3 n_nodes entries");
    for (Index i = 0; i < f_.size(); ++i)
        if (!std::isfinite(f_[i])) throw InputError("external loads contain non-finite values");
}

void DeadLoadTerm::add(const VectorXd&, const LoadPoint& at, const TangentPattern&, bool, SystemState& s,
                       int) const {
    s.R -= at.load * f_;
    s.f_ext += at.load * f_;
}

void DeadLoadTerm::fingerprint(std::uint64_t& h) const {
    const std::uint64_t n = static_cast<std::uint64_t>(f_.size());
    hash_bytes(h, &n, sizeof n);
    if (n) hash_bytes(h, f_.data(), n * sizeof(double));
}

void FollowerPressureTerm::add(const VectorXd& u, const LoadPoint& at, const TangentPattern& pattern, bool tangent,
                               SystemState& s, int) const {
    if (!load_.empty()) add_pressure(load_, u, at.load, s.R, &s.f_ext, &pattern, tangent ? &s.K : nullptr);
}

void FollowerPressureTerm::fingerprint(std::uint64_t& h) const {
    hash_csr(h, load_.shape);
    hash_vector(h, load_.normals);
    hash_vector(h, load_.weights);
    hash_vector(h, load_.pressure);
}

SpringTerm::SpringTerm(meshfree::CsrRows psi, std::vector<double> points, std::vector<double> stiffness)
    : psi_(std::move(psi)), points_(std::move(points)), k_(std::move(stiffness)) {
    const std::size_t n = k_.size() / 3;
    mask_.resize(3 * n);
    weights_.assign(n, 0.0);
    for (std::size_t B = 0; B < n; ++B)
        for (int i = 0; i < 3; ++i) {
            mask_[3 * B + i] = k_[3 * B + i] > 0.0;
            weights_[B] = std::max(weights_[B], k_[3 * B + i]);
        }
}

void SpringTerm::validate(Index n_nodes) const {
    const Index n = static_cast<Index>(k_.size() / 3);
    if (static_cast<Index>(k_.size()) != 3 * n || static_cast<Index>(points_.size()) != 3 * n)
        throw InputError("springs: points and stiffness must have shape (n, 3)");
    check_psi_rows(psi_, n, n_nodes, "springs");
    for (double k : k_)
        if (!(k >= 0.0) || !std::isfinite(k))
            throw InputError("springs: stiffness must be finite and >= 0 N/cm, got " + format_number(k));
    for (double x : points_)
        if (!std::isfinite(x)) throw InputError("springs: points contain non-finite values");
}

void SpringTerm::add(const VectorXd& u, const LoadPoint&, const TangentPattern& pattern, bool tangent,
                     SystemState& s, int) const {
    double* val = tangent ? s.K.valuePtr() : nullptr;
    for (Index B = 0; B < psi_.n_rows; ++B) {
        const auto p0 = psi_.indptr[B], p1 = psi_.indptr[B + 1];
        Vec3 uh = Vec3::Zero();
        for (auto p = p0; p < p1; ++p)
            for (int i = 0; i < 3; ++i) uh[i] += psi_.values[p] * u[3 * psi_.indices[p] + i];
        const double* k = &k_[3 * B];
        for (auto p = p0; p < p1; ++p)
            for (int i = 0; i < 3; ++i) s.R[3 * psi_.indices[p] + i] += psi_.values[p] * k[i] * uh[i];
        if (!val) continue;
        for (auto q = p0; q < p1; ++q)
            for (auto p = p0; p < p1; ++p)
                for (int i = 0; i < 3; ++i)
                    if (k[i] != 0.0)
                        val[pattern.offset(psi_.indices[p], i, psi_.indices[q], i)] +=
                            k[i] * psi_.values[p] * psi_.values[q];
    }
}

std::vector<Restraint> SpringTerm::restraints() const { return {{&points_, &mask_, &weights_}}; }

void SpringTerm::fingerprint(std::uint64_t& h) const {
    hash_csr(h, psi_);
    hash_vector(h, points_);
    hash_vector(h, k_);
}

// -- the problem --------------------------------------------------------------------------------

MechanicsProblem::MechanicsProblem(ScniModel model, MaterialAssignment materials, std::vector<std::int64_t> cell_node)
    : model_(std::move(model)), materials_(std::move(materials)), cell_node_(std::move(cell_node)) {
    validate(model_, materials_);
    if (!cell_node_.empty()) {
        if (static_cast<Index>(cell_node_.size()) != model_.n_cells())
            throw InputError("cell_node must have one entry per cell (" + std::to_string(model_.n_cells()) + ")");
        for (auto c : cell_node_)
            if (c < 0 || c >= model_.n_nodes()) throw InputError("cell_node: node index out of range");
    }
    base_hash_ = kFnvOffset;
    hash_csr(base_hash_, model_.gradients);
    hash_vector(base_hash_, model_.volumes);
    hash_vector(base_hash_, model_.labels);
    hash_vector(base_hash_, model_.fibres);
    hash_vector(base_hash_, cell_node_);
    terms_.push_back(std::make_shared<InternalForceTerm>(model_, materials_));
}

void MechanicsProblem::add_term(std::shared_ptr<const Term> term) {
    if (!term) throw InputError("add_term: no term");
    term->validate(n_nodes());
    terms_.push_back(std::move(term));
    pattern_.reset();
}

void MechanicsProblem::clear_terms() {
    terms_.resize(1);
    pattern_.reset();
}

std::vector<const PenaltyTerm*> MechanicsProblem::penalty_terms() const {
    std::vector<const PenaltyTerm*> out;
    for (const auto& t : terms_)
        if (const auto* p = dynamic_cast<const PenaltyTerm*>(t.get())) out.push_back(p);
    return out;
}

bool MechanicsProblem::symmetric() const {
    for (const auto& t : terms_)
        if (!t->symmetric()) return false;
    return true;
}

std::vector<double> MechanicsProblem::cell_activation(const std::vector<double>& a, const std::string& what) const {
    if (static_cast<Index>(a.size()) != n_nodes())
        throw InputError(what + " must have one value per node (" + std::to_string(n_nodes()) + "), got " +
                         std::to_string(a.size()));
    for (std::size_t i = 0; i < a.size(); ++i)
        if (!std::isfinite(a[i]) || a[i] < 0.0 || a[i] > 1.0)
            throw InputError(what + " at node " + std::to_string(i) + " is " + format_number(a[i]) +
                             ": it must be finite and in [0, 1]");
    if (cell_node_.empty()) return a;
    std::vector<double> c(cell_node_.size());
    for (std::size_t L = 0; L < c.size(); ++L) c[L] = a[cell_node_[L]];
    return c;
}

void MechanicsProblem::set_activation(const std::vector<double>& per_node) {
    model_.activation = per_node.empty() ? std::vector<double>{} : cell_activation(per_node, "activation");
}

const TangentPattern& MechanicsProblem::pattern() const {
    if (!pattern_) {
        std::vector<const meshfree::CsrRows*> rows;
        for (const auto& t : terms_)
            for (const auto* r : t->coupling()) rows.push_back(r);
        pattern_ = std::make_unique<TangentPattern>(n_nodes(), rows);
    }
    return *pattern_;
}

void MechanicsProblem::assemble(const VectorXd& u, const LoadPoint& at, bool tangent, SystemState& out,
                                int threads) const {
    const Index n = 3 * n_nodes();
    if (u.size() != n) throw InputError("u must have 3 n_nodes entries");
    const TangentPattern& pat = pattern();
    out.R = VectorXd::Zero(n);
    out.f_pen = VectorXd::Zero(n);
    out.f_ext = VectorXd::Zero(n);
    out.energy = 0.0;
    if (tangent) out.K = pat.zero_matrix();
    out.projected_cells = 0;
    if (tangent && out.projected) out.K_spd = pat.zero_matrix();  // the projection's correction first
    for (const auto& t : terms_) {
        try {
            t->add(u, at, pat, tangent, out, threads);
        } catch (const PatternError& e) {
            throw Error(t->describe() + " writes a tangent entry outside the sparsity it declared (coupling()): " +
                        e.what());
        }
    }
    require_finite(out.f_ext, "the external force");
    require_finite(out.R, "the residual");
    if (tangent) {
        const double* val = out.K.valuePtr();
        for (Index c = 0; c < out.K.outerSize(); ++c)
            for (auto p = out.K.outerIndexPtr()[c]; p < out.K.outerIndexPtr()[c + 1]; ++p)
                if (!std::isfinite(val[p]))
                    throw NumericalError("the tangent is not finite at node " + std::to_string(c / 3) + " (column " +
                                         std::to_string(c) +
                                         "; overflow: loads or displacements too large for double precision)");
        if (out.projected) {  // K_spd = correction + K (the same pattern: value arrays add)
            double* d = out.K_spd.valuePtr();
            for (Index p = 0; p < out.K.nonZeros(); ++p) d[p] += val[p];
        }
    }
}

void MechanicsProblem::check_rigid_body_modes() const {
    std::vector<Restraint> all;
    for (const auto& t : terms_)
        for (const auto& r : t->restraints()) all.push_back(r);
    mechanics::check_rigid_body_modes(all);
}

std::vector<double> MechanicsProblem::reactions(const VectorXd& u, double load) const {
    std::vector<double> out;
    for (const auto* p : penalty_terms())
        for (const auto& set : p->sets()) {
            const Vec3 r = penalty_reaction(p->boundary(), u, load, set);
            out.insert(out.end(), r.data(), r.data() + 3);
        }
    return out;
}

std::vector<std::string> MechanicsProblem::reaction_names() const {
    std::vector<std::string> out;
    for (const auto* p : penalty_terms()) out.insert(out.end(), p->set_names().begin(), p->set_names().end());
    return out;
}

std::uint64_t MechanicsProblem::fingerprint() const {
    std::uint64_t h = base_hash_;
    for (auto lb : materials_.labels()) hash_bytes(h, &lb, sizeof lb);
    for (const auto& t : terms_) {
        const std::string d = t->describe();
        hash_bytes(h, d.data(), d.size());
        t->fingerprint(h);
    }
    return h;
}

// -- builders -------------------------------------------------------------------------------------

meshfree::CsrRows drop_small_gradients(const meshfree::CsrRows& g, double tol) {
    if (!(tol >= 0.0) || !std::isfinite(tol))
        throw InputError("gradient_drop_tol must be finite and >= 0, got " + format_number(tol));
    if (g.width != 3) throw InputError("smoothed gradients must carry 3 components per entry (3D)");
    meshfree::CsrRows out;
    out.n_rows = g.n_rows;
    out.n_cols = g.n_cols;
    out.width = 3;
    out.indptr.assign(1, 0);
    out.indptr.reserve(g.n_rows + 1);
    out.indices.reserve(g.indices.size());
    out.values.reserve(g.values.size());
    for (Index r = 0; r < g.n_rows; ++r) {
        const auto p0 = g.indptr[r], p1 = g.indptr[r + 1];
        auto entry_max = [&](std::int64_t p) {
            return std::max(std::fabs(g.values[3 * p]), std::max(std::fabs(g.values[3 * p + 1]),
                                                                  std::fabs(g.values[3 * p + 2])));
        };
        double rowmax = 0.0;
        for (auto p = p0; p < p1; ++p) rowmax = std::max(rowmax, entry_max(p));
        for (auto p = p0; p < p1; ++p)
            if (entry_max(p) > tol * rowmax) {
                out.indices.push_back(g.indices[p]);
                out.values.insert(out.values.end(), g.values.begin() + 3 * p, g.values.begin() + 3 * p + 3);
            }
        out.indptr.push_back(static_cast<std::int64_t>(out.indices.size()));
    }
    return out;
}

VectorXd point_loads(const meshfree::CsrRows& psi, const std::vector<double>& weights,
                     const std::vector<double>& values) {
    const Index Q = psi.n_rows;
    check_psi_rows(psi, Q, psi.n_cols, "point loads");
    if (static_cast<Index>(weights.size()) != Q || static_cast<Index>(values.size()) != 3 * Q)
        throw InputError("point loads: weights (Q,) and values (Q, 3) must match the " + std::to_string(Q) +
                         " points");
    VectorXd f = VectorXd::Zero(3 * psi.n_cols);
    for (Index q = 0; q < Q; ++q) {
        double wt[3];
        for (int i = 0; i < 3; ++i) {
            wt[i] = weights[q] * values[3 * q + i];
            if (!std::isfinite(wt[i])) throw InputError("point loads contain non-finite values");
        }
        for (auto p = psi.indptr[q]; p < psi.indptr[q + 1]; ++p)
            for (int i = 0; i < 3; ++i) f[3 * psi.indices[p] + i] += psi.values[p] * wt[i];
    }
    return f;
}

}  // namespace myoscale::mechanics
