// Per-point RK evaluation kernel (SPEC.md §7.2), templated on the dimension
// and the basis size so that the moment matrix is a fixed-size Eigen matrix
// on the stack. Shared by ReproducingKernel::evaluate and the SCNI face
// integration (scni.cpp). Internal header: use shape_functions.hpp.
#pragma once

#include <Eigen/Cholesky>
#include <Eigen/Core>
#include <algorithm>
#include <cstdint>
#include <string>
#include <type_traits>
#include <vector>

#include "myoscale/core/errors.hpp"
#include "myoscale/core/validate.hpp"
#include "myoscale/meshfree/shape_functions.hpp"

namespace myoscale::meshfree::detail {

template <int Dim, int NB>
class PointEvaluator {
public:
    using Vec = Eigen::Matrix<double, NB, 1>;
    using Mat = Eigen::Matrix<double, NB, NB>;

    static std::integral_constant<int, Dim> dim_tag();

    explicit PointEvaluator(const ReproducingKernel& rk) : rk_(rk) {
        for (int i = 0; i < Dim; ++i) inv_h_[i] = 1.0 / rk.basis_scale()[i];
    }

    /// Evaluate Psi (and, if Grad, dPsi/dx_i) at x. Results: ids() (sorted),
    /// psi(), dpsi() (n x Dim). Throws InputError naming the point.
    /// Sorted: return the neighbours in increasing node order (CSR rows);
    /// accumulating callers (SCNI) skip the sort.
    template <bool Grad, bool Sorted = true>
    void eval(const double* x, Index point_id, const char* what) {
        found_.clear();
        collect(x, found_);
        eval_entries<Grad, Sorted>(x, found_.data(), found_.size(), point_id, what);
    }

    /// Append to `out` the grid entries (NodeGrid::entry_data positions) of the nodes whose
    /// kernel is nonzero at x, in the order eval() sums them unsorted. Shape functions count a
    /// row with this first and evaluate it later from the kept entries (eval_entries).
    template <class Out>
    void collect(const double* x, Out& out) const {
        const NodeGrid& grid = rk_.grid();
        const bool box = rk_.parameters().support == SupportShape::Box;
        // Each contiguous run of candidates (node coordinates and reach, stored in bin order by
        // the grid; the reach is the support: a_Ii for box supports, a_I in every direction for
        // radial ones) is filtered without branches: the position of every candidate is
        // written and the count advanced only for the covering ones (about 1 candidate in 3-4
        // is kept, so a branch per candidate was mispredicted often). A covering node's kernel
        // is nonzero unless |x - x_I| / a rounds to 1 (phi(1) = 0 for both splines, positive
        // below, and no product of them underflows): that exact test, the one the kernel
        // evaluation makes, keeps the same nodes as a test of Phi > 0 after evaluating it.
        // (Strides as constants: box entries hold 2 dim doubles, radial ones dim + 1.)
        const std::int32_t* ids0 = grid.entry_ids();
        grid.for_each_run(x, [&](const std::int32_t* ids, const double* data, std::int64_t count, int) {
            const std::size_t at = out.size();
            out.resize(at + static_cast<std::size_t>(count));
            std::uint32_t* hit = out.data() + at;
            const auto e0 = static_cast<std::uint32_t>(ids - ids0);
            std::int64_t m = 0;
            if (box) {
                for (std::int64_t k = 0; k < count; ++k) {
                    const double* d = data + k * (2 * Dim);
                    bool in = true;
                    for (int i = 0; i < Dim; ++i) in &= std::abs(x[i] - d[i]) < d[Dim + i];
                    hit[m] = static_cast<std::uint32_t>(k);
                    m += in;
                }
            } else {
                for (std::int64_t k = 0; k < count; ++k) {
                    const double* d = data + k * (Dim + 1);
                    double r2 = 0.0;
                    for (int i = 0; i < Dim; ++i) {
                        const double dx = x[i] - d[i];
                        r2 += dx * dx;
                    }
                    hit[m] = static_cast<std::uint32_t>(k);
                    m += r2 < d[Dim] * d[Dim];
                }
            }
            // (|dx| < (1 - 1e-6) a certainly gives |dx| / a < 1 after rounding: the division
            // and square root are only made for the few nodes near their support's edge.)
            constexpr double kSure = 1.0 - 1e-6;
            std::int64_t kept = 0;
            for (std::int64_t j = 0; j < m; ++j) {
                const std::uint32_t k = hit[j];
                bool nonzero;
                if (box) {
                    const double* d = data + static_cast<std::int64_t>(k) * (2 * Dim);
                    nonzero = true;
                    for (int i = 0; i < Dim; ++i) {
                        const double dx = std::abs(x[i] - d[i]);
                        nonzero &= dx < kSure * d[Dim + i] || dx / d[Dim + i] < 1.0;
                    }
                } else {
                    const double* d = data + static_cast<std::int64_t>(k) * (Dim + 1);
                    double r2 = 0.0;
                    for (int i = 0; i < Dim; ++i) {
                        const double dx = x[i] - d[i];
                        r2 += dx * dx;
                    }
                    nonzero = r2 < kSure * (d[Dim] * d[Dim]) || std::sqrt(r2) / d[Dim] < 1.0;
                }
                hit[kept] = e0 + k;
                kept += nonzero;
            }
            out.resize(at + static_cast<std::size_t>(kept));
        });
    }

    /// eval() on the entries collect() found at x (n of them).
    template <bool Grad, bool Sorted = true>
    void eval_entries(const double* x, const std::uint32_t* entries, std::size_t n_entries, Index point_id,
                      const char* what) {
        load<Grad>(x, entries, n_entries);
        if (nbr_.empty())
            throw InputError(describe_point(what, point_id, x, Dim) +
                             " lies outside every nodal support: enlarge the supports (dilation d) "
                             "or move the point into the nodes' region");
        // Sorted: summed in increasing node order (the order of the CSR row) through order_,
        // without moving the 64-byte records; otherwise in the order they were found.
        if constexpr (Sorted) sort_order();
        const std::size_t n = nbr_.size();
        auto at = [&](std::size_t j) -> const Neighbour& { return nbr_[Sorted ? order_[j] : j]; };
        Mat M = Mat::Zero();
        Mat Mk[Dim];
        if constexpr (Grad)
            for (int k = 0; k < Dim; ++k) Mk[k].setZero();
        constexpr bool linear = NB == Dim + 1;
        if constexpr (linear) {
            // One matrix at a time (its NB^2 sums stay in registers; the four of 3D spilled
            // to the stack per neighbour), each entry (w H_a) H_b summed over the neighbours
            // in the same order as the loop below: the same sums bit for bit.
            accumulate(M, n, at, [](const Neighbour& q) { return q.phi; });
            if constexpr (Grad)
                for (int k = 0; k < Dim; ++k) accumulate(Mk[k], n, at, [k](const Neighbour& q) { return q.dphi[k]; });
        } else
        for (std::size_t j = 0; j < n; ++j) {
            const Neighbour& q = at(j);
            const Vec H = basis(q.xi);
            M.noalias() += (q.phi * H) * H.transpose();
            if constexpr (Grad) {
                for (int k = 0; k < Dim; ++k) {
                    if constexpr (!linear) {
                        const Vec Hk = basis_derivative(q.xi, k);
                        const Mat HHk = (q.phi * Hk) * H.transpose();
                        Mk[k].noalias() += HHk + HHk.transpose();
                    }
                    Mk[k].noalias() += (q.dphi[k] * H) * H.transpose();
                }
            }
        }
        if constexpr (Grad && linear) {
            // Linear basis: H_,k = e_{k+1} / h_k is constant, so
            // sum_I Phi (H_,k H^T + H H_,k^T) = (e_{k+1} m0^T + m0 e_{k+1}^T) / h_k
            // with m0 = sum_I Phi H = M e_0: no per-neighbour work.
            for (int k = 0; k < Dim; ++k) {
                Mk[k].row(1 + k) += M.col(0).transpose() * inv_h_[k];
                Mk[k].col(1 + k) += M.col(0) * inv_h_[k];
            }
        }
        Eigen::LLT<Mat> llt(M);
        const bool factored = llt.info() == Eigen::Success;
        if (!(factored && certainly_conditioned(llt, M))) {
            const double rc = factored ? llt.rcond() : 0.0;
            if (!(rc >= rk_.parameters().rcond_min)) throw_singular(x, point_id, what, rc);
        }
        Vec e0 = Vec::Zero();
        e0[0] = 1.0;
        // One step of iterative refinement per solve: the reproduction error
        // sum_I Psi_I H(x_I - x) - H(0) equals the residual M b - e_0 of the
        // solve, so refining it keeps RK-1 at round-off also on random nodes.
        Vec b = llt.solve(e0);
        b += llt.solve(e0 - M * b);
        Vec bk[Dim];
        if constexpr (Grad)
            for (int k = 0; k < Dim; ++k) {
                const Vec rhs = -(Mk[k] * b);
                bk[k] = llt.solve(rhs);
                bk[k] += llt.solve(rhs - M * bk[k]);
            }
        ids_.resize(n);
        psi_.resize(n);
        if constexpr (Grad) dpsi_.resize(n * Dim);
        for (std::size_t j = 0; j < n; ++j) {
            const Neighbour& q = at(j);
            const Vec H = basis(q.xi);
            const double bH = b.dot(H);
            ids_[j] = q.id;
            psi_[j] = bH * q.phi;
            if constexpr (Grad)
                for (int k = 0; k < Dim; ++k) {
                    const double bHk = linear ? b[1 + k] * inv_h_[k] : b.dot(basis_derivative(q.xi, k));
                    dpsi_[j * Dim + k] = (bk[k].dot(H) + bHk) * q.phi + bH * q.dphi[k];
                }
        }
    }

    const std::vector<Index>& ids() const { return ids_; }
    const std::vector<double>& psi() const { return psi_; }
    const std::vector<double>& dpsi() const { return dpsi_; }

private:
    struct Neighbour {
        Index id;
        double xi[Dim];
        double phi;
        double dphi[Dim];
    };

    /// The neighbour records of the entries collect() found (their kernels, in that order).
    template <bool Grad>
    void load(const double* x, const std::uint32_t* entries, std::size_t n) {
        const NodeGrid& grid = rk_.grid();
        const bool box = rk_.parameters().support == SupportShape::Box;
        const KernelKind kind = rk_.parameters().kernel;
        const std::int32_t* ids = grid.entry_ids();
        nbr_.resize(n);
        for (std::size_t j = 0; j < n; ++j) {
            const double* xI = grid.entry_data(entries[j]);
            const double* a = xI + Dim;
            double dx[Dim];
            for (int i = 0; i < Dim; ++i) dx[i] = x[i] - xI[i];
            Neighbour& q = nbr_[j];
            q.id = ids[entries[j]];
            for (int i = 0; i < Dim; ++i) q.xi[i] = dx[i] * inv_h_[i];
            double* g = Grad ? q.dphi : nullptr;
            q.phi = box ? box_kernel<Dim>(kind, dx, a, g) : radial_kernel<Dim>(kind, dx, a[0], g);
        }
    }

    // Positions of the neighbours in increasing node order (CSR rows). The neighbours
    // themselves stay in the order they were found (sorting keys of 8 bytes instead of
    // moving 64-byte records): id << 32 | position, ids < 2^31 (NodeGrid refuses more).
    // Up to 256 neighbours (3D scattered nodes at d = 2: ~48) each one's place is the number of
    // smaller ids (ids are distinct: the same order as sorting): a loop without branches that
    // the compiler vectorises, where std::sort on random ids mispredicted a branch per step
    // (8 % of a 10^5-node evaluation).
    void sort_order() {
        const std::size_t n = nbr_.size();
        order_.resize(n);
        if (n <= 256) {
            rank_ids_.resize(n);
            for (std::size_t j = 0; j < n; ++j) rank_ids_[j] = static_cast<std::int32_t>(nbr_[j].id);
            const std::int32_t* id = rank_ids_.data();
            for (std::size_t j = 0; j < n; ++j) {
                const std::int32_t v = id[j];
                std::uint32_t r = 0;
                for (std::size_t i = 0; i < n; ++i) r += id[i] < v ? 1u : 0u;
                order_[r] = static_cast<std::uint32_t>(j);
            }
            return;
        }
        keys_.resize(n);
        for (std::size_t j = 0; j < n; ++j)
            keys_[j] = (static_cast<std::uint64_t>(nbr_[j].id) << 32) | static_cast<std::uint64_t>(j);
        bool sorted = true;
        for (std::size_t j = 1; j < n && sorted; ++j) sorted = keys_[j - 1] < keys_[j];
        if (!sorted) std::sort(keys_.begin(), keys_.end());
        for (std::size_t j = 0; j < n; ++j) order_[j] = static_cast<std::uint32_t>(keys_[j] & 0xffffffffu);
    }

    /// The reciprocal condition number of M certainly passes rcond_min: 1 / (|M|_1 |L^-1|_inf
    /// |L^-1|_1) is a lower bound of the true one (M^-1 = L^-T L^-1), and Eigen's estimate
    /// (llt.rcond(), whose |M^-1|_1 estimate is a lower bound) is at least the true value, so
    /// a pass here is a pass there (with 1 % to spare for round-off). Only the points that fail
    /// it pay for the estimate, which then decides (and is quoted) as before.
    bool certainly_conditioned(const Eigen::LLT<Mat>& llt, const Mat& M) const {
        const Mat Linv = llt.matrixL().solve(Mat::Identity());
        const double m1 = M.cwiseAbs().colwise().sum().maxCoeff();
        const double l1 = Linv.cwiseAbs().colwise().sum().maxCoeff();
        const double linf = Linv.cwiseAbs().rowwise().sum().maxCoeff();
        return 1.0 / (m1 * l1 * linf) >= 1.01 * rk_.parameters().rcond_min;  // NaN or Inf: false
    }

    /// A += sum_j (w_j H_j) H_j^T over the n neighbours at(0..n-1) (linear basis H = (1, xi)).
    template <class At, class Weight>
    static void accumulate(Mat& A, std::size_t n, const At& at, const Weight& weight) {
        double s[NB][NB] = {};
        for (std::size_t j = 0; j < n; ++j) {
            const Neighbour& q = at(j);
            double H[NB], wH[NB];
            H[0] = 1.0;
            for (int i = 0; i < Dim; ++i) H[1 + i] = q.xi[i];
            const double w = weight(q);
            for (int a = 0; a < NB; ++a) wH[a] = w * H[a];
            for (int b = 0; b < NB; ++b)
                for (int a = 0; a < NB; ++a) s[b][a] += wH[a] * H[b];
        }
        for (int b = 0; b < NB; ++b)
            for (int a = 0; a < NB; ++a) A(a, b) += s[b][a];
    }

    static Vec basis(const double* xi) {
        Vec H;
        H[0] = 1.0;
        for (int i = 0; i < Dim; ++i) H[1 + i] = xi[i];
        if constexpr (NB > Dim + 1) {
            int m = 1 + Dim;
            for (int i = 0; i < Dim; ++i)
                for (int j = i; j < Dim; ++j) H[m++] = xi[i] * xi[j];
        }
        return H;
    }

    /// dH/dx_k in scaled coordinates: d xi_i / dx_k = delta_ik / h_k.
    Vec basis_derivative(const double* xi, int k) const {
        Vec Hk = Vec::Zero();
        Hk[1 + k] = inv_h_[k];
        if constexpr (NB > Dim + 1) {
            int m = 1 + Dim;
            for (int i = 0; i < Dim; ++i)
                for (int j = i; j < Dim; ++j, ++m)
                    Hk[m] = ((i == k ? xi[j] : 0.0) + (j == k ? xi[i] : 0.0)) * inv_h_[k];
        }
        return Hk;
    }

    [[noreturn]] void throw_singular(const double* x, Index point_id, const char* what, double rc) const {
        const int need = NB;
        const char* basis = NB > Dim + 1 ? "quadratic" : "linear";
        throw InputError(describe_point(what, point_id, x, Dim) + ": the moment matrix is singular or "
                         "ill-conditioned (reciprocal condition number " + format_number(rc) + " < rcond_min " +
                         format_number(rk_.parameters().rcond_min) + "; " + std::to_string(nbr_.size()) +
                         " nodes cover it, the " + basis + " basis in " + std::to_string(Dim) +
                         "D needs at least " + std::to_string(need) +
                         " in general position): use a larger support (dilation d)" +
                         (NB > Dim + 1 ? ", d >= 2 for the quadratic basis on grids" : ""));
    }

    const ReproducingKernel& rk_;
    double inv_h_[Dim];
    std::vector<Neighbour> nbr_;
    Buffer<std::uint32_t> found_;  ///< eval: the grid entries collect() found
    std::vector<std::int32_t> rank_ids_;
    std::vector<std::uint64_t> keys_;
    std::vector<std::uint32_t> order_;
    std::vector<Index> ids_;
    std::vector<double> psi_, dpsi_;
};

template <class E>
struct Tag {
    using type = E;
};

/// Call f(Tag<PointEvaluator<Dim, NB>>{}) for the kernel's dimension and basis
/// (each thread then constructs its own evaluator of that type).
template <class F>
void dispatch(const ReproducingKernel& rk, F&& f) {
    const bool quad = rk.parameters().basis == BasisOrder::Quadratic;
    switch (rk.dim()) {
        case 1: if (quad) f(Tag<PointEvaluator<1, 3>>{}); else f(Tag<PointEvaluator<1, 2>>{}); break;
        case 2: if (quad) f(Tag<PointEvaluator<2, 6>>{}); else f(Tag<PointEvaluator<2, 3>>{}); break;
        case 3: if (quad) f(Tag<PointEvaluator<3, 10>>{}); else f(Tag<PointEvaluator<3, 4>>{}); break;
        default: throw InputError("meshfree: dim must be 1, 2 or 3, got " + std::to_string(rk.dim()));
    }
}

}  // namespace myoscale::meshfree::detail
