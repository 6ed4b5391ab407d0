// Time loop of the RK-Galerkin FHN (SPEC.md §1.5): forward Euler (eq 8.9)
// with lumped or consistent mass, the IMEX option, the power-iteration bound,
// event-list stimulation and arrival detection (core/crossings).
#include <algorithm>
#include <cmath>
#include <limits>

#include "myoscale/core/crossings.hpp"
#include "myoscale/core/errors.hpp"
#include "myoscale/core/interrupt.hpp"
#include "myoscale/core/memory.hpp"
#include "myoscale/core/parallel.hpp"
#include "myoscale/core/steps.hpp"
#include "myoscale/core/validate.hpp"
#include "myoscale/excitation/monodomain.hpp"

namespace myoscale::excitation {

namespace {

constexpr Index kRowBlock = 8192;  // rows per thread at least (a block of K rows is ~0.3 ms of work)

/// parallel_blocks over [0, n) in blocks of at least min_block, without entering an OpenMP
/// region when there is one block (small models take many cheap steps: CG iterations).
template <class Body>
void blocks(Index n, int threads, Index min_block, Body&& body) {
    const int T = block_count(n, threads, min_block);
    if (T == 1) {
        body(0, Index(0), n);
        return;
    }
    parallel_blocks(n, T, body);
}

/// y = Ψ x for a Csr32 (parallel over rows).
void csr_apply(const Csr32& A, const double* x, double* y, int threads) {
    blocks(A.n_rows, threads, kRowBlock, [&](int, Index r0, Index r1) {
        for (Index r = r0; r < r1; ++r) {
            double acc = 0.0;
            for (auto k = A.indptr[r]; k < A.indptr[r + 1]; ++k) acc += A.values[k] * x[A.indices[k]];
            y[r] = acc;
        }
    });
}

double dot(const VectorXd& a, const VectorXd& b) { return a.dot(b); }

/// y = alpha M x + beta K x (M lumped or consistent on K's pattern).
void operator_apply(const MonodomainSystem& s, bool consistent, double alpha, double beta, const double* x, double* y,
                    int threads) {
    const Csr32& K = s.stiffness;
    blocks(s.n_nodes, threads, kRowBlock, [&](int, Index r0, Index r1) {
        for (Index r = r0; r < r1; ++r) {
            double kx = 0.0, mx = 0.0;
            for (auto k = K.indptr[r]; k < K.indptr[r + 1]; ++k) {
                kx += K.values[k] * x[K.indices[k]];
                if (consistent) mx += s.mass_values[k] * x[K.indices[k]];
            }
            if (!consistent) mx = s.lumped_mass[r] * x[r];
            y[r] = alpha * mx + beta * kx;
        }
    });
}

VectorXd operator_diagonal(const MonodomainSystem& s, bool consistent, double alpha, double beta) {
    const Csr32& K = s.stiffness;
    VectorXd d(s.n_nodes);
    for (Index r = 0; r < s.n_nodes; ++r) {
        double kd = 0.0, md = consistent ? 0.0 : s.lumped_mass[r];
        for (auto k = K.indptr[r]; k < K.indptr[r + 1]; ++k)
            if (K.indices[k] == r) {
                kd = K.values[k];
                if (consistent) md = s.mass_values[k];
            }
        d[r] = alpha * md + beta * kd;
    }
    return d;
}

/// Jacobi-preconditioned CG on (alpha M + beta K) x = b, warm start x. Returns iterations.
int cg_solve(const MonodomainSystem& s, bool consistent, double alpha, double beta, const VectorXd& diag,
             const VectorXd& b, VectorXd& x, double tol, int max_it, int threads, const char* what) {
    const Index n = s.n_nodes;
    VectorXd r(n), z(n), p(n), Ap(n);
    operator_apply(s, consistent, alpha, beta, x.data(), Ap.data(), threads);
    r = b - Ap;
    const double bn = std::max(b.norm(), std::numeric_limits<double>::min());
    if (r.norm() <= tol * bn) return 0;
    z = r.cwiseQuotient(diag);
    p = z;
    double rz = dot(r, z);
    for (int it = 1; it <= max_it; ++it) {
        operator_apply(s, consistent, alpha, beta, p.data(), Ap.data(), threads);
        const double pAp = dot(p, Ap);
        if (!(pAp > 0.0)) throw SolverError(std::string(what) + ": CG broke down (p.Ap = " + format_number(pAp) + ")");
        const double a = rz / pAp;
        x += a * p;
        r -= a * Ap;
        const double rn = r.norm();
        if (!std::isfinite(rn)) throw NumericalError(std::string(what) + ": CG residual turned non-finite");
        if (rn <= tol * bn) return it;
        z = r.cwiseQuotient(diag);
        const double rz1 = dot(r, z);
        p = z + (rz1 / rz) * p;
        rz = rz1;
    }
    throw SolverError(std::string(what) + ": CG did not reach the relative residual " + format_number(tol) + " in " +
                      std::to_string(max_it) + " iterations (raise cg_max_iterations)");
}

void validate_run_options(const MonodomainOptions& o) {
    auto pos = [](const char* n, double v) {
        if (!(std::isfinite(v) && v > 0.0))
            throw InputError(std::string("MonodomainOptions.") + n + " = " + format_number(v) + " must be finite and > 0");
    };
    if (!(std::isfinite(o.dt) && o.dt >= 0.0))
        throw InputError("MonodomainOptions.dt = " + format_number(o.dt) + " must be finite and >= 0 (0: automatic)");
    pos("dt_max", o.dt_max);
    if (!(std::isfinite(o.t_end) && o.t_end >= 0.0))
        throw InputError("MonodomainOptions.t_end = " + format_number(o.t_end) + " must be finite and >= 0");
    if (!(std::isfinite(o.stimulus_current) && std::abs(o.stimulus_current) <= kMaxFhnStimulus))
        throw InputError("MonodomainOptions.stimulus_current = " + format_number(o.stimulus_current) +
                         " must be finite with |Is| <= " + format_number(kMaxFhnStimulus));
    if (!(std::isfinite(o.stimulus_duration) && o.stimulus_duration >= 0.0))
        throw InputError("MonodomainOptions.stimulus_duration = " + format_number(o.stimulus_duration) +
                         " must be finite and >= 0");
    if (o.event_times.size() != o.event_zones.size())
        throw InputError("MonodomainOptions.event_times and event_zones must have the same length (" +
                         std::to_string(o.event_times.size()) + " vs " + std::to_string(o.event_zones.size()) + ")");
    for (std::size_t e = 0; e < o.event_times.size(); ++e) {
        if (!(std::isfinite(o.event_times[e]) && o.event_times[e] >= 0.0))
            throw InputError("event_times[" + std::to_string(e) + "] = " + format_number(o.event_times[e]) +
                             " must be finite and >= 0");
        if (e > 0 && o.event_times[e] < o.event_times[e - 1])
            throw InputError("event_times must be in time order: event " + std::to_string(e) + " at t = " +
                             format_number(o.event_times[e]) + " comes after t = " + format_number(o.event_times[e - 1]));
    }
    if (!std::isfinite(o.level)) throw InputError("MonodomainOptions.level must be finite");
    if (!(std::isfinite(o.bound_v_lo) && std::isfinite(o.bound_v_hi) && o.bound_v_lo <= o.bound_v_hi))
        throw InputError("MonodomainOptions.bound_v_lo <= bound_v_hi (finite) is required");
    if (o.power_iterations < 1) throw InputError("MonodomainOptions.power_iterations must be >= 1");
    pos("power_tol", o.power_tol);
    pos("cg_tol", o.cg_tol);
    if (o.cg_max_iterations < 1) throw InputError("MonodomainOptions.cg_max_iterations must be >= 1");
}

}  // namespace

StabilityInfo monodomain_stability(const MonodomainSystem& s, const FhnParameters& p, const MonodomainOptions& o) {
    validate(p);
    validate_run_options(o);
    const Index n = s.n_nodes;
    StabilityInfo info;
    info.max_abs_fprime = max_abs_reaction_derivative(p, o.bound_v_lo, o.bound_v_hi);
    // deterministic start vector (an LCG), mean removed (the constant mode has eigenvalue 0)
    VectorXd x(n);
    std::uint64_t state = 0x9E3779B97F4A7C15ull;
    for (Index i = 0; i < n; ++i) {
        state = state * 6364136223846793005ull + 1442695040888963407ull;
        x[i] = static_cast<double>(state >> 11) / 9007199254740992.0 - 0.5;
    }
    x.array() -= x.mean();
    // Lanczos on the operator A = M^-1 K, self-adjoint in the M inner product (lumped: on
    // M_L^-1/2 K M_L^-1/2). The Krylov space after k steps contains the k-th power iterate, so
    // its largest Ritz value is at least the power iteration's Rayleigh quotient and converges
    // much faster where the top of the spectrum is dense (grids: λ_2/λ_1 -> 1). No
    // reorthogonalisation: lost orthogonality only duplicates converged Ritz values.
    const VectorXd inv_sqrt_m = s.lumped_mass.cwiseSqrt().cwiseInverse();
    const VectorXd mdiag = s.consistent ? operator_diagonal(s, true, 1.0, 0.0) : VectorXd();
    auto m_dot = [&](const VectorXd& a, const VectorXd& b) {
        if (!s.consistent) return a.dot(b);
        VectorXd mb(n);
        operator_apply(s, true, 1.0, 0.0, b.data(), mb.data(), o.threads);
        return a.dot(mb);
    };
    auto apply_a = [&](const VectorXd& v, VectorXd& out) {  // out = A v
        if (!s.consistent) {
            VectorXd tv = v.cwiseProduct(inv_sqrt_m);
            csr_apply(s.stiffness, tv.data(), out.data(), o.threads);
            out = out.cwiseProduct(inv_sqrt_m);
        } else {
            VectorXd kv(n);
            csr_apply(s.stiffness, v.data(), kv.data(), o.threads);
            out = v;  // warm start
            cg_solve(s, true, 1.0, 0.0, mdiag, kv, out, 1e-12, o.cg_max_iterations, o.threads, "Lanczos (M solve)");
        }
    };
    x /= std::sqrt(m_dot(x, x));
    VectorXd v_prev = VectorXd::Zero(n), wv(n);
    std::vector<double> alpha, beta;
    double lambda = 0.0, beta_prev = 0.0;
    for (int it = 1; it <= std::min<Index>(o.power_iterations, n); ++it) {
        if (it % 16 == 0) check_interrupt("monodomain stability estimate");
        apply_a(x, wv);
        const double a = m_dot(x, wv);
        wv -= a * x + beta_prev * v_prev;
        const double b = std::sqrt(std::max(0.0, m_dot(wv, wv)));
        alpha.push_back(a);
        // largest eigenvalue of the tridiagonal T_k = -(smallest of -T_k)
        std::vector<double> dneg(alpha.size()), eneg(beta.begin(), beta.end());
        for (std::size_t i = 0; i < alpha.size(); ++i) dneg[i] = -alpha[i];
        for (auto& e : eneg) e = -e;
        const double lam = alpha.size() == 1 ? alpha[0] : -symmetric_tridiagonal_min_eigenvalue(dneg, eneg);
        info.iterations = it;
        if (!std::isfinite(lam)) throw NumericalError("monodomain stability estimate turned non-finite");
        const bool converged = it > 2 && std::abs(lam - lambda) <= o.power_tol * std::abs(lam);
        lambda = lam;
        if (converged || !(b > 1e-14 * std::abs(lam))) break;  // converged, or an invariant subspace
        beta.push_back(b);
        v_prev = x;
        x = wv / b;
        beta_prev = b;
    }
    info.lambda_max = p.c1 * lambda;
    info.dt_bound = o.scheme == MonodomainScheme::ForwardEuler ? 2.0 / (info.lambda_max + info.max_abs_fprime)
                                                               : 2.0 / info.max_abs_fprime;
    if (o.dt == 0.0) {
        info.dt = std::min(o.dt_max, 0.9 * info.dt_bound);
    } else {
        if (o.dt > info.dt_bound)
            throw StabilityError("dt = " + format_number(o.dt) + " is above the stability bound dt_c = " +
                                 format_number(info.dt_bound) +
                                 (o.scheme == MonodomainScheme::ForwardEuler
                                      ? " = 2/(lambda_max(M^-1 c1 K) + max|f'|) with lambda_max = " + format_number(info.lambda_max)
                                      : std::string(" = 2/max|f'| (IMEX: explicit reaction)")) +
                                 " and max|f'| = " + format_number(info.max_abs_fprime) + "; use dt <= " +
                                 format_number(info.dt_bound) + " (or dt = 0 for min(dt_max, 0.9 dt_c))");
        info.dt = o.dt;
    }
    return info;
}

double monodomain_run_memory_bytes(const MonodomainSystem& s, const MonodomainOptions& o, Index n_probes, double dt) {
    const double steps = std::min(o.t_end / dt, 9e15);
    const double n = static_cast<double>(s.n_nodes);
    // the step's buffers: per slot the per-cell results (IMEX / consistent) or, on several threads, the
    // targets (4 B) and side entries (8 B, at most one per slot); per cell the shifted-list flags;
    // per node F, the side pointers and the values row of K
    return 8.0 * (16.0 * n + 2.0 * s.n_quadrature) + 12.0 * static_cast<double>(s.cell_nodes.size()) +
           2.0 * static_cast<double>(s.n_cells) +
           8.0 * (steps + 1.0) * n_probes + 8.0 * n * static_cast<double>(o.snapshot_times.size()) +
           48.0 * n;  // detector state and a few events per node
}

namespace {

constexpr int kLanes = 16;  // cells of one shared block processed together (the inner loops run over them: 16 lanes
                             // are four AVX2 accumulation chains per Gauss point instead of two)
/// Four doubles (GCC vector extension: one AVX2 register in the AVX2 clone, two SSE2 ones in the
/// baseline); unaligned loads and stores through V4u.
typedef double V4 __attribute__((vector_size(32)));
typedef double V4u __attribute__((vector_size(32), aligned(8), may_alias));
// (-Wpsabi: a V4 is never passed to a function that is not inlined; the pragma holds to the end of the file)
#pragma GCC diagnostic ignored "-Wpsabi"
__attribute__((always_inline)) inline V4 load4(const double* p) { return *reinterpret_cast<const V4u*>(p); }
__attribute__((always_inline)) inline void store4(double* p, V4 v) { *reinterpret_cast<V4u*>(p) = v; }
/// Sums of n x 4 lanes (registers): axpy adds c x[0..4n).
template <int n>
struct SumLanes {
    V4 v[n] = {};
    __attribute__((always_inline)) void axpy(double c, const double* x) {
        for (int i = 0; i < n; ++i) v[i] += c * load4(x + 4 * i);
    }
    /// (this + o) into out[0..4n)
    __attribute__((always_inline)) void store_sum(const SumLanes& o, double* out) const {
        for (int i = 0; i < n; ++i) store4(out + 4 * i, v[i] + o.v[i]);
    }
};

/// The reaction r at a Gauss point is kept in kRLanes slots: kRPad zeros, the kLanes lanes, zeros:
/// the run path reads it shifted by up to kLineMax - 1 lanes either way.
constexpr int kLineMax = 4;  // nodes per line of the run path (longer lines are split)
constexpr int kRPad = 4;
constexpr int kRLanes = kRPad + kLanes + kRPad;
constexpr int kOutLanes = kLanes + kRPad;  // a line's sums: kLanes + kLineMax - 1 <= kOutLanes

/// The shared Ψ blocks by column (local node): the entries of block b's column a at
/// [ptr[b (stride) + a], + 1), in increasing point order, so G_a = Σ_k B_ka r_k is summed in the
/// same order as by rows (bit-identical) but in registers, one store per node.
struct BlockColumns {
    Index stride = 0;  ///< n_loc_max + 1
    std::vector<std::int64_t> ptr;
    std::vector<std::int32_t> point;
    std::vector<double> value;
};

BlockColumns block_columns(const MonodomainSystem& s, Index nl_max) {
    BlockColumns bc;
    const Index U = s.n_blocks(), q = s.points_per_cell;
    bc.stride = nl_max + 1;
    bc.ptr.assign(static_cast<std::size_t>(U * bc.stride), 0);
    bc.point.resize(s.block_local.size());
    bc.value.resize(s.block_local.size());
    std::int64_t pos = 0;
    std::vector<std::int64_t> count(nl_max + 1);
    for (Index b = 0; b < U; ++b) {
        const std::int64_t* bp = s.block_entry_ptr.data() + b * (q + 1);
        std::fill(count.begin(), count.end(), 0);
        for (auto e = bp[0]; e < bp[q]; ++e) ++count[s.block_local[e] + 1];
        std::int64_t* cp = bc.ptr.data() + b * bc.stride;
        cp[0] = pos;
        for (Index a = 0; a < nl_max; ++a) cp[a + 1] = cp[a] + count[a + 1];
        std::vector<std::int64_t> fill(cp, cp + nl_max);
        for (Index k = 0; k < q; ++k)
            for (auto e = bp[k]; e < bp[k + 1]; ++e) {
                const auto f = fill[s.block_local[e]]++;
                bc.point[f] = static_cast<std::int32_t>(k);
                bc.value[f] = s.block_values[e];
            }
        pos = cp[nl_max];
    }
    return bc;
}

/// The cells order[i], order[i+1], ... (before i1) processed together: at most kLanes sharing a block.
inline int group_length(const MonodomainSystem& s, const std::int32_t* order, Index i, Index i1) {
    const std::int32_t b = s.cell_block[order[i]];
    int L = 1;
    while (L < kLanes && i + L < i1 && s.cell_block[order[i + L]] == b) ++L;
    return L;
}

/// Per cell c > 0: 1 if its list idx[ptr[c]..ptr[c+1]) is the list of cell c - 1 plus one entry
/// by entry (neighbouring cells of a grid row): a group of such cells reads d, and adds its
/// results, through contiguous runs (one vector per local node instead of one index per lane).
std::vector<char> shifted_lists(const MonodomainSystem& s, const std::int32_t* idx) {
    std::vector<char> f(s.n_cells, 0);
    for (Index c = 1; c < s.n_cells; ++c) {
        const auto p0 = s.cell_node_ptr[c - 1], p1 = s.cell_node_ptr[c], n = s.cell_node_ptr[c + 1] - p1;
        if (n != p1 - p0) continue;
        bool ok = true;
        for (Index a = 0; a < n && ok; ++a) ok = idx[p1 + a] == idx[p0 + a] + 1;
        f[c] = ok;
    }
    return f;
}

/// A group of the lumped step: `length` cells from position i; `run`: they are consecutive cells
/// whose lists are shifted by one (shifted_lists) and the last list plus kLanes stays below N, so
/// lane j reads d[n0[a] + j] straight from d and F receives, per line of consecutive nodes of the
/// list, one vector of sums (reaction_range's run path).
struct LumpedGroup {
    int length = 1;
    bool run = false;
};

/// Runs of at least this many cells take the run path (shorter ones join a group of kLanes).
constexpr int kMinRunLanes = 8;

/// The lumped step's groups: a run of kMinRunLanes..kLanes cells of one block when there is one at
/// i (the whole group one run: a grid row's cells), otherwise group_length's kLanes cells. The
/// same on any number of threads (step_work orders the side entries by it).
inline LumpedGroup lumped_group(const MonodomainSystem& s, const char* node_shift, const std::int32_t* order, Index i,
                                Index i1) {
    const int L0 = group_length(s, order, i, i1);
    int R = 1;
    while (R < L0 && order[i + R] == order[i + R - 1] + 1 && node_shift[order[i + R]]) ++R;
    if (R >= kMinRunLanes) {
        const auto c = order[i];
        const auto last = s.cell_nodes[s.cell_node_ptr[c + 1] - 1];
        if (static_cast<Index>(last) + kLanes <= s.n_nodes) return {R, true};
    }
    return {L0, false};
}

/// Buffers of the explicit step, sized once per run (no allocation per step).
struct StepWork {
    std::vector<char> node_shift, target_shift;  ///< shifted_lists of cell_nodes and of the targets
    BlockColumns columns;
    std::vector<double> gbuf;   ///< reaction_pass: per-cell results G_c = B^T r_c, node-major (slot_position)
    std::vector<double> lanes;  ///< per thread: d_loc, G (n_loc_max x kLanes), v, W (q x kLanes), r (q x kRLanes)
    Index lane_stride = 0;
    Index nl_max = 0;           ///< the most nodes covering a cell
    int threads = 1;       ///< of reaction_pass
    int tile_threads = 1;  ///< of lumped_step
    // lumped_step: F accumulated in place, acc[target[slot]] += G_c (processing order: tile by
    // tile, per group of cells (group_length) local node by local node, the group's cells in
    // order); target = cell_nodes on one thread. On several threads a
    // node whose first cell lies in an earlier thread's range (deferred) receives the later
    // threads' results in side entries acc[N + k] (one per slot), added after the region in the
    // same order: the sums, and so the results, do not depend on the number of threads.
    std::vector<double> acc;                          ///< N (+ side entries)
    std::vector<std::int32_t> target;                 ///< per slot (cell_nodes layout); empty: cell_nodes
    std::vector<std::vector<std::int32_t>> deferred;  ///< per thread: nodes updated after the region
    std::vector<std::int64_t> side_ptr;               ///< N + 1 (deferred nodes only nonempty): side entries of I
    std::vector<char> cell_direct;                    ///< per cell: every target is its node (no side entry); empty: all
    // K's rows with a shared pattern whose values agree with the pattern's first row within
    // kStiffnessRowTolerance (a box grid with uniform fibres: every interior row) read that row's
    // values (the same for all of them, in cache), so four consecutive such nodes are updated
    // together, SIMD over the nodes (each lane the arithmetic of one row: bit-identical to it)
    std::vector<std::int64_t> k_values;  ///< N: start of the values row I reads (K.indptr[I] or its pattern's first row)
};

/// Two rows of K with one pattern share values when they agree within this, relative to the
/// largest entry of the first (round-off of the coordinates: ~1e-15).
constexpr double kStiffnessRowTolerance = 1e-12;

/// StepWork::k_values: per node the values row its update reads.
std::vector<std::int64_t> stiffness_value_rows(const MonodomainSystem& s) {
    const Csr32& K = s.stiffness;
    std::vector<std::int64_t> v(K.indptr.begin(), K.indptr.end() - 1);
    if (s.stiffness_row_pattern.empty()) return v;
    std::vector<Index> first(s.stiffness_pattern_ptr.size() - 1, -1);
    for (Index I = 0; I < s.n_nodes; ++I) {
        Index& r = first[s.stiffness_row_pattern[I]];
        if (r < 0) {
            r = I;
            continue;
        }
        const double* a = K.values.data() + K.indptr[r];
        const double* b = K.values.data() + K.indptr[I];
        const auto n = K.indptr[r + 1] - K.indptr[r];
        double amax = 0.0, dmax = 0.0;
        for (std::int64_t k = 0; k < n; ++k) {
            amax = std::max(amax, std::abs(a[k]));
            dmax = std::max(dmax, std::abs(a[k] - b[k]));
        }
        if (dmax <= kStiffnessRowTolerance * amax) v[I] = K.indptr[r];
    }
    return v;
}

StepWork step_work(const MonodomainSystem& s, int threads, bool lumped) {
    StepWork wk;
    Index nl_max = 0;
    for (Index c = 0; c < s.n_cells; ++c) nl_max = std::max<Index>(nl_max, s.cell_node_ptr[c + 1] - s.cell_node_ptr[c]);
    wk.threads = block_count(s.n_cells, threads, 256);
    const Index T = static_cast<Index>(s.tile_cell_ptr.size()) - 1;
    wk.tile_threads = block_count(T, threads, 2);
    wk.columns = block_columns(s, nl_max);
    wk.nl_max = nl_max;
    wk.lane_stride = kLanes * (2 * nl_max + 2 * s.points_per_cell) + kRLanes * s.points_per_cell;
    wk.lanes.assign(static_cast<std::size_t>(wk.lane_stride) * std::max(wk.threads, wk.tile_threads), 0.0);
    wk.node_shift = shifted_lists(s, s.cell_nodes.data());
    wk.k_values = stiffness_value_rows(s);
    if (!lumped) {
        wk.gbuf.assign(s.cell_nodes.size(), 0.0);
        return wk;
    }
    const Index N = s.n_nodes;
    std::int64_t side = 0;
    if (wk.tile_threads > 1) {
        // the thread ranges of parallel_blocks, and per deferred node its side entries in order
        std::vector<Index> range_lo(T);
        parallel_blocks(T, wk.tile_threads, [&](int, Index t0, Index t1) {
            for (Index t = t0; t < t1; ++t) range_lo[t] = t0;
        });
        wk.target.assign(s.cell_nodes.begin(), s.cell_nodes.end());
        wk.side_ptr.assign(N + 1, 0);
        for (Index t = 0; t < T; ++t)  // count
            for (auto i = s.tile_cell_ptr[t]; i < s.tile_cell_ptr[t + 1]; ++i) {
                const Index c = s.tile_cells[i];
                for (auto k = s.cell_node_ptr[c]; k < s.cell_node_ptr[c + 1]; ++k)
                    if (s.node_first_tile[s.cell_nodes[k]] < range_lo[t]) ++wk.side_ptr[s.cell_nodes[k] + 1];
            }
        for (Index I = 0; I < N; ++I) wk.side_ptr[I + 1] += wk.side_ptr[I];
        side = wk.side_ptr[N];
        std::vector<std::int64_t> fill(wk.side_ptr.begin(), wk.side_ptr.end() - 1);
        for (Index t = 0; t < T; ++t) {  // in processing order: thread ranges are ascending tiles
            const std::int32_t* order = s.tile_cells.data() + s.tile_cell_ptr[t];
            const Index n = s.tile_cell_ptr[t + 1] - s.tile_cell_ptr[t];
            for (Index i = 0; i < n;) {
                const int L = lumped_group(s, wk.node_shift.data(), order, i, n).length;
                const Index nl = s.cell_node_ptr[order[i] + 1] - s.cell_node_ptr[order[i]];
                for (Index a = 0; a < nl; ++a)
                    for (int j = 0; j < L; ++j) {
                        const auto k = s.cell_node_ptr[order[i + j]] + a;
                        const auto I = s.cell_nodes[k];
                        if (s.node_first_tile[I] < range_lo[t]) wk.target[k] = static_cast<std::int32_t>(N + fill[I]++);
                    }
                i += L;
            }
        }
        wk.deferred.assign(wk.tile_threads, {});
        parallel_blocks(T, wk.tile_threads, [&](int th, Index t0, Index t1) {
            for (auto k = s.tile_node_ptr[t0]; k < s.tile_node_ptr[t1]; ++k)
                if (s.node_first_tile[s.tile_nodes[k]] < t0) wk.deferred[th].push_back(s.tile_nodes[k]);
        });
    }
    if (!wk.target.empty()) {
        wk.cell_direct.assign(s.n_cells, 1);
        for (Index c = 0; c < s.n_cells; ++c)
            for (auto k = s.cell_node_ptr[c]; k < s.cell_node_ptr[c + 1]; ++k)
                if (wk.target[k] != s.cell_nodes[k]) wk.cell_direct[c] = 0;
    }
    wk.acc.assign(static_cast<std::size_t>(N + side), 0.0);
    wk.target_shift = wk.target.empty() ? wk.node_shift : shifted_lists(s, wk.target.data());
    return wk;
}

// The step kernels (reaction_range, lumped_range) are compiled twice on x86-64 Linux with GCC:
// for AVX2 (4 doubles per vector: the kLanes cells of a group in four vectors; chosen at load
// time when the CPU has it) and for the baseline (SSE2). AVX2 without FMA, so both clones round
// identically (no contraction): the results do not depend on the clone.
#if defined(__GNUC__) && !defined(__clang__) && defined(__x86_64__) && defined(__linux__) && \
    !defined(MYOSCALE_NO_TARGET_CLONES)
#define MYOSCALE_MONODOMAIN_CLONES __attribute__((target_clones("avx2", "default")))
#else
#define MYOSCALE_MONODOMAIN_CLONES
#endif

/// The explicit part over the cells order[i0..i1) (grouped by block; buf: one thread's lanes).
/// The per-cell results go to gbuf's node-major positions (slot_position) or, with target,
/// are added in place: acc[target[slot]] += G_c (per group local node by local node, the
/// group's cells in order; target_shift: shifted_lists of target). With target the cells go
/// in lumped_group's groups; a run group (a grid row's cells, each list the previous one plus
/// one) reads d in place (lane j of local node a: d[n0[a] + j], n0 the first cell's list) and,
/// per line of consecutive nodes n0[a_s..a_s+m) of the list (m <= kLineMax), sums the line's
/// results per node in registers, F[n0[a_s] + p] += Σ_t G_{a_s+t}[p - t] (t ascending, each
/// G by its column entries in point order), one vector add per line instead of m x kLanes
/// scattered adds (those waited for the stores of the previous local node they overlapped).
MYOSCALE_MONODOMAIN_CLONES
void reaction_range(const MonodomainSystem& s, const FhnParameters& p, double dt, const double* d, double* w,
                    const StepWork& wk, double* gbuf, const std::int32_t* target, const char* target_shift,
                    double* buf, const std::int32_t* order, Index i0, Index i1) {
    const BlockColumns& bc = wk.columns;
    const int q = s.points_per_cell;
    const Index nl_max = wk.nl_max;
    double* dl = buf;                      // nl x kLanes
    double* gl = dl + nl_max * kLanes;     // nl x kLanes
    double* vq = gl + nl_max * kLanes;     // q x kLanes
    double* wl = vq + q * kLanes;          // q x kLanes
    double* rq = wl + q * kLanes + kRPad;  // q x kRLanes (lane j of point k at k kRLanes + j; the pads stay 0)
    const FhnParameters pl = p;            // a local copy: no aliasing with the buffers (SIMD)
    Index i = i0;
    while (i < i1) {
        LumpedGroup grp;
        if (target) grp = lumped_group(s, wk.node_shift.data(), order, i, i1);
        else grp.length = group_length(s, order, i, i1);
        const int L = grp.length;
        const std::int32_t b = s.cell_block[order[i]];
        const Index nl = s.cell_node_ptr[order[i] + 1] - s.cell_node_ptr[order[i]];
        const std::int32_t* n0 = s.cell_nodes.data() + s.cell_node_ptr[order[i]];
        int t_run[kLanes + 1], nt = 0;
        if (!grp.run) {
            // runs of lanes [run[r], run[r+1]): consecutive cells whose lists are shifted by one
            // (shifted_lists), so lane j of a run reads d[n[a] + j - run[r]] with n the run's first list
            int d_run[kLanes + 1], nd = 0;
            for (int j = 0; j < L; ++j) {
                const Index c = order[i + j];
                const bool next = j > 0 && c == order[i + j - 1] + 1;
                if (!(next && wk.node_shift[c])) d_run[nd++] = j;
                if (target && !(next && target_shift[c])) t_run[nt++] = j;
            }
            d_run[nd] = L;
            t_run[nt] = L;
            for (int r = 0; r < nd; ++r) {
                const int j0 = d_run[r], j1 = d_run[r + 1];
                const std::int32_t* nr = s.cell_nodes.data() + s.cell_node_ptr[order[i + j0]];
                for (Index a = 0; a < nl; ++a) {
                    const double* src = d + nr[a] - j0;
                    double* dst = dl + a * kLanes;
                    for (int j = j0; j < j1; ++j) dst[j] = src[j];
                }
            }
            for (Index a = 0; a < nl; ++a)  // padded lanes repeat the last cell
                for (int j = L; j < kLanes; ++j) dl[a * kLanes + j] = dl[a * kLanes + L - 1];
            // the node-major result positions are scattered (node I's run spans ~4 planes of cells):
            // fetch their lines now, so the writes at the end of the group do not wait for them
            if (!target)
                for (int j = 0; j < L; ++j) {
                    const std::int32_t* pos = s.slot_position.data() + s.cell_node_ptr[order[i + j]];
                    for (Index a = 0; a < nl; ++a) __builtin_prefetch(gbuf + pos[a], 1, 3);
                }
        }
        const std::int64_t* bp = s.block_entry_ptr.data() + static_cast<std::size_t>(b) * (q + 1);
        const double* bw = s.block_weights.data() + static_cast<std::size_t>(b) * q;
        const std::int32_t* loc = s.block_local.data();
        const double* val = s.block_values.data();
        if (grp.run) {
            // v = B d_loc with d_loc read in place (lanes >= L read nodes past the run: finite
            // values whose results are discarded, r = 0 there). Two sums per lane, of the even
            // and the odd entries (eight independent chains: one chain waited 3 cycles per entry)
            for (int k = 0; k < q; ++k) {
                SumLanes<kLanes / 4> even, odd;
                auto e = bp[k];
                for (; e + 2 <= bp[k + 1]; e += 2) {
                    even.axpy(val[e], d + n0[loc[e]]);
                    odd.axpy(val[e + 1], d + n0[loc[e + 1]]);
                }
                if (e < bp[k + 1]) even.axpy(val[e], d + n0[loc[e]]);
                even.store_sum(odd, vq + k * kLanes);
            }
        } else {
            for (int k = 0; k < q; ++k) {  // v = B d_loc (the lanes are independent: SIMD over them)
                double acc[kLanes] = {};
                for (auto e = bp[k]; e < bp[k + 1]; ++e) {
                    const double bv = val[e];
                    const double* __restrict x = dl + loc[e] * kLanes;
#pragma omp simd
                    for (int j = 0; j < kLanes; ++j) acc[j] += bv * x[j];
                }
                for (int j = 0; j < kLanes; ++j) vq[k * kLanes + j] = acc[j];
            }
        }
        // the reaction at the points, SIMD over the lanes (W gathered into them; padded lanes
        // repeat the last cell and get r = 0)
        for (int j = 0; j < kLanes; ++j) {
            const double* wc = w + static_cast<Index>(order[i + std::min(j, L - 1)]) * q;
            for (int k = 0; k < q; ++k) wl[k * kLanes + j] = wc[k];
        }
        for (int k = 0; k < q; ++k) {
            const double bwk = bw[k];
            const double* __restrict vk = vq + k * kLanes;
            double* __restrict rk = rq + k * kRLanes;
            double* __restrict wk = wl + k * kLanes;
#pragma omp simd
            for (int j = 0; j < kLanes; ++j) {
                const double v = vk[j], wq = wk[j];
                rk[j] = bwk * fhn_reaction(pl, v, wq);
                wk[j] = wq + dt * fhn_recovery(pl, v, wq);
            }
            for (int j = L; j < kLanes; ++j) rk[j] = 0.0;
        }
        for (int j = 0; j < L; ++j) {
            double* wc = w + static_cast<Index>(order[i + j]) * q;
            for (int k = 0; k < q; ++k) wc[k] = wl[k * kLanes + j];
        }
        const std::int64_t* cp = bc.ptr.data() + static_cast<std::size_t>(b) * bc.stride;
        if (grp.run) {
            bool direct = wk.cell_direct.empty();
            if (!direct) {
                direct = true;
                for (int j = 0; j < L; ++j) direct = direct && wk.cell_direct[order[i + j]];
            }
            for (Index as = 0; as < nl;) {
                int m = 1;
                while (m < kLineMax && as + m < nl && n0[as + m] == n0[as] + m) ++m;
                // two sums per lane (of local nodes as, as + 2 and as + 1, as + 3: independent chains)
                SumLanes<kOutLanes / 4> even, odd;
                auto column = [&](SumLanes<kOutLanes / 4>& sum, int t, std::int64_t e) {
                    sum.axpy(bc.value[e], rq + bc.point[e] * kRLanes - t);
                };
                int t = 0;
                for (; t + 2 <= m; t += 2) {
                    auto e = cp[as + t], f = cp[as + t + 1];
                    const auto e1 = cp[as + t + 1], f1 = cp[as + t + 2];
                    for (; e < e1 && f < f1; ++e, ++f) {
                        column(even, t, e);
                        column(odd, t + 1, f);
                    }
                    for (; e < e1; ++e) column(even, t, e);
                    for (; f < f1; ++f) column(odd, t + 1, f);
                }
                if (t < m)
                    for (auto e = cp[as + t]; e < cp[as + t + 1]; ++e) column(even, t, e);
                alignas(32) double acc[kOutLanes];
                even.store_sum(odd, acc);
                const int P = L + m - 1;
                if (direct) {
                    double* dst = gbuf + n0[as];  // the P nodes of the line (no others: another thread's)
                    int j = 0;
                    for (; j + 4 <= P; j += 4) store4(dst + j, load4(dst + j) + load4(acc + j));
                    for (; j < P; ++j) dst[j] += acc[j];
                } else {
                    // the line's sum of node n0[as] + p goes to the target of one of its slots (local
                    // node as + min(p, m - 1) of lane p - that): a side entry on a later thread
                    for (int pp = 0; pp < P; ++pp) {
                        const int t = std::min(pp, m - 1);
                        gbuf[target[s.cell_node_ptr[order[i + pp - t]] + as + t]] += acc[pp];
                    }
                }
                as += m;
            }
        } else {
            for (Index a = 0; a < nl; ++a) {  // G = B^T r, by columns (the same order of terms as by rows)
                double acc[kLanes] = {};
                for (auto e = cp[a]; e < cp[a + 1]; ++e) {
                    const double bv = bc.value[e];
                    const double* __restrict x = rq + bc.point[e] * kRLanes;
#pragma omp simd
                    for (int j = 0; j < kLanes; ++j) acc[j] += bv * x[j];
                }
                for (int j = 0; j < kLanes; ++j) gl[a * kLanes + j] = acc[j];
            }
            if (target) {  // per local node, the runs of lanes in order (lane j of a run: gbuf[t[a] + j - j0])
                const std::int32_t* tg[kLanes];
                for (int r = 0; r < nt; ++r) tg[r] = target + s.cell_node_ptr[order[i + t_run[r]]];
                for (Index a = 0; a < nl; ++a)
                    for (int r = 0; r < nt; ++r) {
                        const int j0 = t_run[r], j1 = t_run[r + 1];
                        double* dst = gbuf + tg[r][a] - j0;
                        const double* g = gl + a * kLanes;
                        for (int j = j0; j < j1; ++j) dst[j] += g[j];
                    }
            } else {
                for (int j = 0; j < L; ++j) {
                    const std::int32_t* pos = s.slot_position.data() + s.cell_node_ptr[order[i + j]];
                    for (Index a = 0; a < nl; ++a) gbuf[pos[a]] = gl[a * kLanes + j];
                }
            }
        }
        i += L;
    }
}

/// The explicit part, per cell: v_q = B d_loc, r_q = w_q f(v_q, W_q), W_q += dt g(v_q, W_q),
/// G_c = B^T r (into wk.gbuf). Cells of one block go kLanes at a time (a short last group is
/// padded: every cell runs the same arithmetic, so the result does not depend on the grouping
/// or the threads).
void reaction_pass(const MonodomainSystem& s, const FhnParameters& p, double dt, const double* d, double* w,
                   StepWork& wk) {
    auto body = [&](int t, Index i0, Index i1) {
        reaction_range(s, p, dt, d, w, wk, wk.gbuf.data(), nullptr, nullptr,
                       wk.lanes.data() + static_cast<std::size_t>(wk.lane_stride) * t, s.block_cells.data(), i0, i1);
    };
    if (wk.threads == 1) body(0, 0, s.n_cells);
    else parallel_blocks(s.n_cells, wk.threads, body);
}

/// Σ_k x[idx[k]] (times a[k]) for k in [k0, k1) with four partial sums (entry k into sum k mod 4,
/// added as (s0 + s1) + (s2 + s3)): the sums are independent chains, not one add latency per entry.
/// (Without idx: x[k], a contiguous run.)
template <bool Weighted>
inline double sum4(const double* a, const std::int32_t* idx, const double* x, std::int64_t k0, std::int64_t k1) {
    double s0 = 0.0, s1 = 0.0, s2 = 0.0, s3 = 0.0;
    auto term = [&](std::int64_t k) { return Weighted ? a[k] * x[idx[k]] : x[k]; };
    std::int64_t k = k0;
    for (; k + 4 <= k1; k += 4) {
        s0 += term(k);
        s1 += term(k + 1);
        s2 += term(k + 2);
        s3 += term(k + 3);
    }
    if (k < k1) s0 += term(k++);
    if (k < k1) s1 += term(k++);
    if (k < k1) s2 += term(k++);
    return (s0 + s1) + (s2 + s3);
}

/// F_I = Σ over the slots of node I (cell order) of the per-cell results.
inline double gather_node(const MonodomainSystem& s, const double* gbuf, Index I) {
    return sum4<false>(nullptr, nullptr, gbuf, s.node_slot_ptr[I], s.node_slot_ptr[I + 1]);
}

void gather(const MonodomainSystem& s, const StepWork& wk, double* F, int threads) {
    blocks(s.n_nodes, threads, kRowBlock, [&](int, Index r0, Index r1) {
        for (Index I = r0; I < r1; ++I) F[I] = gather_node(s, wk.gbuf.data(), I);
    });
}

/// The lumped forward-Euler update of node I fused with the product K d, F its complete sum of
/// per-cell results: d'_I = d_I + dt (F + stim_I - c1 (K d)_I) / M_L,I (stim may be null).
inline void lumped_node(const MonodomainSystem& s, const FhnParameters& p, double dt, const double* d, const double* stim,
                        const std::int64_t* k_values, double F, double* dn, Index I) {
    const Csr32& K = s.stiffness;
    if (stim) F += stim[I];
    const auto k0 = K.indptr[I], k1 = K.indptr[I + 1];
    const double kd = s.stiffness_row_pattern.empty()
                          ? sum4<true>(K.values.data(), K.indices.data(), d, k0, k1)
                          : sum4<true>(K.values.data() + k_values[I],  // the same columns as I + pattern offsets
                                       s.stiffness_pattern_offsets.data() +
                                           s.stiffness_pattern_ptr[s.stiffness_row_pattern[I]],
                                       d + I, 0, k1 - k0);
    dn[I] = d[I] + dt * (F - p.c1 * kd) / s.lumped_mass[I];
}

/// lumped_node for the four nodes I..I+3, which read the same values row with the same pattern:
/// lane l does node I + l's arithmetic (sum4's four chains, then the update), so the result is
/// bit-identical to four lumped_node calls. Always inlined: a call compiled it for the baseline
/// (SSE2, its sums spilled to the stack) instead of inside lumped_list's AVX2 clone.
__attribute__((always_inline)) inline void lumped_node4(const MonodomainSystem& s, const FhnParameters& p, double dt, const double* d, const double* stim,
                         const std::int64_t* k_values, const double* F, double* dn, Index I) {
    const Csr32& K = s.stiffness;
    const double* val = K.values.data() + k_values[I];
    const std::int32_t* off = s.stiffness_pattern_offsets.data() + s.stiffness_pattern_ptr[s.stiffness_row_pattern[I]];
    const std::int64_t n = K.indptr[I + 1] - K.indptr[I];
    const double* x = d + I;
    V4 s0 = {}, s1 = {}, s2 = {}, s3 = {};  // explicit vectors: GCC kept arrays of four in SSE halves on the stack
    std::int64_t k = 0;
    for (; k + 4 <= n; k += 4) {
        s0 += val[k] * load4(x + off[k]);
        s1 += val[k + 1] * load4(x + off[k + 1]);
        s2 += val[k + 2] * load4(x + off[k + 2]);
        s3 += val[k + 3] * load4(x + off[k + 3]);
    }
    if (k < n) {
        s0 += val[k] * load4(x + off[k]);
        ++k;
    }
    if (k < n) {
        s1 += val[k] * load4(x + off[k]);
        ++k;
    }
    if (k < n) s2 += val[k] * load4(x + off[k]);
    const V4 kd = (s0 + s1) + (s2 + s3);
    const V4 f = stim ? load4(F) + load4(stim + I) : load4(F);
    store4(dn + I, load4(d + I) + dt * (f - p.c1 * kd) / load4(s.lumped_mass.data() + I));
}

/// The update of the nodes nodes[0..n) (a tile's completed nodes) from their sums acc[I] (then
/// reset to 0 for the next step); deferred: their side entries are added first, in order.
MYOSCALE_MONODOMAIN_CLONES
void lumped_list(const MonodomainSystem& s, const FhnParameters& p, double dt, const double* d, const double* stim,
                 const std::int64_t* k_values, double* acc, const std::int64_t* side_ptr, double* dn,
                 const std::int32_t* nodes, Index n) {
    const Index N = s.n_nodes;
    const bool shared = !s.stiffness_row_pattern.empty();
    for (Index k = 0; k < n;) {
        const Index I = nodes[k];
        if (shared && !side_ptr && k + 4 <= n && nodes[k + 3] == I + 3 &&
            s.stiffness_row_pattern[I + 3] == s.stiffness_row_pattern[I] && k_values[I + 3] == k_values[I] &&
            s.stiffness_row_pattern[I + 1] == s.stiffness_row_pattern[I] && k_values[I + 1] == k_values[I] &&
            s.stiffness_row_pattern[I + 2] == s.stiffness_row_pattern[I] && k_values[I + 2] == k_values[I]) {
            // nodes[k..k+3] = I..I+3 (the list is increasing)
            double F[4];
            for (int l = 0; l < 4; ++l) {
                F[l] = acc[I + l];
                acc[I + l] = 0.0;
            }
            lumped_node4(s, p, dt, d, stim, k_values, F, dn, I);
            k += 4;
            continue;
        }
        double F = acc[I];
        acc[I] = 0.0;
        if (side_ptr)
            for (auto e = side_ptr[I]; e < side_ptr[I + 1]; ++e) {
                F += acc[N + e];
                acc[N + e] = 0.0;
            }
        lumped_node(s, p, dt, d, stim, k_values, F, dn, I);
        ++k;
    }
}

/// One lumped forward-Euler step in tiles (MonodomainSystem::tile_cells): per tile the reaction
/// pass over its cells, adding the per-cell results into F in place (StepWork::acc), then the
/// update of the nodes the tile completes, while F and d are in cache. Threads take contiguous
/// tile ranges; a node whose cells reach into an earlier thread's range is updated after all
/// threads are done (wk.deferred), with the later threads' results from its side entries: the
/// same sums in the same order on any number of threads.
void lumped_step(const MonodomainSystem& s, const FhnParameters& p, double dt, const double* d, double* w,
                 const double* stim, StepWork& wk, double* dn) {
    const std::int32_t* target = wk.target.empty() ? s.cell_nodes.data() : wk.target.data();
    double* acc = wk.acc.data();
    auto body = [&](int th, Index t0, Index t1) {
        double* buf = wk.lanes.data() + static_cast<std::size_t>(wk.lane_stride) * th;
        for (Index t = t0; t < t1; ++t) {
            const auto c0 = s.tile_cell_ptr[t], c1 = s.tile_cell_ptr[t + 1];
            reaction_range(s, p, dt, d, w, wk, acc, target, wk.target_shift.data(), buf, s.tile_cells.data() + c0, 0,
                           c1 - c0);
            const auto n0 = s.tile_node_ptr[t], n1 = s.tile_node_ptr[t + 1];
            if (wk.tile_threads == 1) {
                lumped_list(s, p, dt, d, stim, wk.k_values.data(), acc, nullptr, dn, s.tile_nodes.data() + n0, n1 - n0);
            } else {
                for (auto k = n0; k < n1; ++k) {
                    const auto I = s.tile_nodes[k];
                    if (s.node_first_tile[I] >= t0) lumped_list(s, p, dt, d, stim, wk.k_values.data(), acc, nullptr, dn, &I, 1);
                }
            }
        }
    };
    const Index T = static_cast<Index>(s.tile_cell_ptr.size()) - 1;
    if (wk.tile_threads == 1) {
        body(0, 0, T);
        return;
    }
    parallel_blocks(T, wk.tile_threads, body);
    parallel_blocks(static_cast<Index>(wk.deferred.size()), wk.tile_threads, [&](int, Index j0, Index j1) {
        for (Index j = j0; j < j1; ++j)
            lumped_list(s, p, dt, d, stim, wk.k_values.data(), acc, wk.side_ptr.data(), dn, wk.deferred[j].data(),
                        static_cast<Index>(wk.deferred[j].size()));
    });
}

}  // namespace

void monodomain_euler_steps(const MonodomainSystem& s, const FhnParameters& p, double dt, Index n_steps, VectorXd& d,
                            VectorXd& w, std::vector<double>& scratch, int threads) {
    const Index n = s.n_nodes;
    if (d.size() != n || w.size() != s.n_quadrature) throw InputError("d / w have the wrong size");
    scratch.resize(n);
    double* dn = scratch.data();
    // coupling.excite calls this once per step (the stimulus and the detector act between
    // steps): building the work buffers (K's shared rows, the side entries, ...) at every call
    // cost ~2 ms a step at 10^4 nodes, as much as the step. They depend on the system and the
    // thread count only, so they are kept; F's accumulator is zeroed on entry (a step that
    // threw may have left it dirty). A caller that finds them in use builds its own.
    std::unique_lock<std::mutex> lock(s.step_cache->mutex, std::try_to_lock);
    std::unique_ptr<StepWork> own;
    StepWork* wkp = nullptr;
    if (lock.owns_lock()) {
        MonodomainStepCache& c = *s.step_cache;
        if (!c.work || c.owner != &s || c.threads != threads) {
            c.work.reset();
            c.work = std::make_shared<StepWork>(step_work(s, threads, true));
            c.owner = &s;
            c.threads = threads;
        }
        wkp = static_cast<StepWork*>(c.work.get());
        std::fill(wkp->acc.begin(), wkp->acc.end(), 0.0);
    } else {
        own = std::make_unique<StepWork>(step_work(s, threads, true));
        wkp = own.get();
    }
    StepWork& wk = *wkp;
    for (Index step = 0; step < n_steps; ++step) {
        check_interrupt("monodomain steps");
        lumped_step(s, p, dt, d.data(), w.data(), nullptr, wk, dn);
        std::copy(dn, dn + n, d.data());
    }
}

MonodomainResult run_monodomain(const MonodomainSystem& s, const FhnParameters& p, const Csr32& loads,
                                const Csr32& probes, const MonodomainOptions& o, const ProgressFn& progress) {
    MonodomainResult res;
    res.stability = monodomain_stability(s, p, o);  // validates p and o
    const double dt = res.stability.dt;
    const Index n = s.n_nodes;
    const Index n_zones = loads.n_rows;
    if (loads.n_cols != n && n_zones > 0) throw InputError("zone loads have the wrong number of columns");
    if (probes.n_rows > 0 && probes.n_cols != n) throw InputError("probe shape functions have the wrong number of columns");
    for (auto z : o.event_zones)
        if (z < 0 || z >= n_zones)
            throw InputError("event_zones: zone " + std::to_string(z) + " does not exist (" + std::to_string(n_zones) +
                             " zones)");
    const Index N = step_count(o.t_end, dt, "t_end");
    res.n_steps = N;
    const Index Ks = step_count(o.stimulus_duration, dt, "stimulus_duration");
    // events -> (start, end) steps; default: every zone at t = 0
    std::vector<Index> ev_zone, ev_start;
    if (o.event_times.empty()) {
        for (Index z = 0; z < n_zones; ++z) { ev_zone.push_back(z); ev_start.push_back(0); }
    } else {
        for (std::size_t e = 0; e < o.event_times.size(); ++e) {
            ev_zone.push_back(o.event_zones[e]);
            ev_start.push_back(step_count(o.event_times[e], dt, "event_times"));
        }
    }
    std::vector<Index> snap_steps;
    for (double t : o.snapshot_times) {
        const Index k = step_count(t, dt, "snapshot_times");
        if (k > N) throw InputError("snapshot_times: t = " + format_number(t) + " is after t_end = " + format_number(o.t_end));
        snap_steps.push_back(k);
    }
    require_memory("monodomain run (" + std::to_string(N) + " steps, " + std::to_string(n) + " nodes)",
                   monodomain_run_memory_bytes(s, o, probes.n_rows, dt));

    const auto rest = rest_state(p);
    VectorXd d = VectorXd::Constant(n, rest.v), dn(n), F(n), stim = VectorXd::Zero(n), vn(n), rhs(n), delta = VectorXd::Zero(n);
    VectorXd w = VectorXd::Constant(s.n_quadrature, rest.w);
    VectorXd d_prev = o.scheme == MonodomainScheme::Imex ? d : VectorXd();  // IMEX: d^{n-1} (the warm start)
    StepWork wk = step_work(s, o.threads, !(o.scheme == MonodomainScheme::Imex || s.consistent));
    const bool imex = o.scheme == MonodomainScheme::Imex;
    const bool cons = s.consistent;
    const double beta_imex = dt * p.c1;
    const VectorXd diag = imex ? operator_diagonal(s, cons, 1.0, beta_imex)
                               : (cons ? operator_diagonal(s, true, 1.0, 0.0) : VectorXd());
    const Index P = probes.n_rows;
    std::vector<double> probe_hist;
    probe_hist.reserve(static_cast<std::size_t>((N + 1) * P));
    std::vector<double> pv(P);
    auto record_probes = [&]() {
        if (P == 0) return;
        csr_apply(probes, d.data(), pv.data(), o.threads);
        probe_hist.insert(probe_hist.end(), pv.begin(), pv.end());
    };
    std::vector<double> snaps;
    auto record_snapshots = [&](Index step) {
        for (Index k : snap_steps)
            if (k == step) {
                res.snapshot_steps.push_back(step);
                snaps.insert(snaps.end(), vn.data(), vn.data() + n);
            }
    };
    CrossingOptions co;
    co.level = o.level;
    co.direction = CrossingDirection::Down;
    co.interpolate = o.interpolate;
    CrossingDetector det(n, co);
    csr_apply(s.psi_nodes, d.data(), vn.data(), o.threads);
    det.update(0.0, vn.data());
    record_probes();
    record_snapshots(0);

    std::vector<int> zone_on(n_zones, 0);
    std::vector<int> zone_prev(n_zones, -1);
    for (Index step = 0; step < N; ++step) {
        if (interrupt_requested()) {
            res.interrupted = true;
            break;
        }
        if (progress && step % 256 == 0 && step > 0 && !progress(static_cast<long>(step), static_cast<long>(N))) break;
        // stimulus of step n: zones with an event k_e <= n < k_e + Ks
        std::fill(zone_on.begin(), zone_on.end(), 0);
        for (std::size_t e = 0; e < ev_zone.size(); ++e) {
            if (ev_start[e] > step) break;  // events are in time order
            if (step < ev_start[e] + Ks) zone_on[ev_zone[e]] = 1;
        }
        if (zone_on != zone_prev) {
            stim.setZero();
            for (Index z = 0; z < n_zones; ++z)
                if (zone_on[z])
                    for (auto k = loads.indptr[z]; k < loads.indptr[z + 1]; ++k)
                        stim[loads.indices[k]] += o.stimulus_current * loads.values[k];
            zone_prev = zone_on;
        }
        if (!imex && !cons) {  // lumped mass: reaction, gather, K d and update in tiles
            lumped_step(s, p, dt, d.data(), w.data(), stim.data(), wk, dn.data());
        } else {
            reaction_pass(s, p, dt, d.data(), w.data(), wk);
            gather(s, wk, F.data(), o.threads);
            F += stim;
        }
        if (!imex && cons) {  // consistent mass: M delta = F - c1 K d
            csr_apply(s.stiffness, d.data(), rhs.data(), o.threads);
            rhs = F - p.c1 * rhs;
            res.cg_iterations += cg_solve(s, true, 1.0, 0.0, diag, rhs, delta, o.cg_tol, o.cg_max_iterations, o.threads,
                                          "consistent-mass step");
            dn = d + dt * delta;
        } else if (imex) {  // IMEX: (M + dt c1 K) d' = M d + dt F
            operator_apply(s, cons, 1.0, 0.0, d.data(), rhs.data(), o.threads);
            rhs += dt * F;
            // warm start: d^n + (d^n - d^{n-1}), the linear extrapolation (a smooth wave: the first
            // residual is O(dt^2) instead of O(dt); CG stops at the same relative residual)
            if (step > 0) dn = 2.0 * d - d_prev;
            else dn = d;
            d_prev = d;
            res.cg_iterations += cg_solve(s, cons, 1.0, beta_imex, diag, rhs, dn, o.cg_tol, o.cg_max_iterations, o.threads,
                                          "IMEX step");
        }
        csr_apply(s.psi_nodes, dn.data(), vn.data(), o.threads);
        for (Index I = 0; I < n; ++I)
            if (!std::isfinite(vn[I]))
                throw NumericalError("monodomain: V turned non-finite at step " + std::to_string(step + 1) + " (t = " +
                                     format_number((step + 1) * dt) + "), " +
                                     meshfree::describe_point("node", I, s.nodes.data() + I * s.dim, s.dim) +
                                     " (overflow: check dt against the bound " + format_number(res.stability.dt_bound) + ")");
        d.swap(dn);
        det.update(static_cast<double>(step + 1) * dt, vn.data());
        record_probes();
        record_snapshots(step + 1);
        res.steps_done = step + 1;
    }
    res.arrival.assign(n, std::numeric_limits<double>::quiet_NaN());
    for (const auto& e : det.events())
        if (std::isnan(res.arrival[e.signal])) res.arrival[e.signal] = e.coordinate;
    res.crossings.assign(det.counts().begin(), det.counts().end());
    const Index rows = P > 0 ? static_cast<Index>(probe_hist.size()) / P : res.steps_done + 1;
    res.probe_v = RowMatrixXd::Zero(rows, P);
    if (P > 0) std::copy(probe_hist.begin(), probe_hist.end(), res.probe_v.data());
    res.snapshots_v = RowMatrixXd::Zero(static_cast<Index>(res.snapshot_steps.size()), n);
    if (!snaps.empty()) std::copy(snaps.begin(), snaps.end(), res.snapshots_v.data());
    res.d_final = d;
    res.w_final = w;
    csr_apply(s.psi_nodes, d.data(), vn.data(), o.threads);
    res.v_final = vn;
    return res;
}

}  // namespace myoscale::excitation
