// Neural trees: tree type and validation, resampling at dx, FHN on the tree
// with the junction current balance, arrival times and NMJ events (SPEC.md
// §1.4, §2.1). See cable_tree.hpp.
#include "myoscale/excitation/cable_tree.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <numeric>
#include <string>

#include "myoscale/core/crossings.hpp"
#include "myoscale/core/errors.hpp"
#include "myoscale/core/interrupt.hpp"
#include "myoscale/core/memory.hpp"
#include "myoscale/core/steps.hpp"
#include "myoscale/core/validate.hpp"

namespace myoscale::excitation {

namespace {

std::string node_name(Index i) { return "node " + std::to_string(i); }

Index find_root(std::vector<Index>& uf, Index i) {
    while (uf[i] != i) {
        uf[i] = uf[uf[i]];
        i = uf[i];
    }
    return i;
}

/// Children of every node in CSR form (ascending child order).
void children_csr(const std::vector<Index>& parent, std::vector<Index>& ptr, std::vector<Index>& ch) {
    const Index n = static_cast<Index>(parent.size());
    ptr.assign(n + 1, 0);
    for (Index i = 0; i < n; ++i)
        if (parent[i] >= 0) ++ptr[parent[i] + 1];
    for (Index i = 0; i < n; ++i) ptr[i + 1] += ptr[i];
    ch.assign(ptr[n], 0);
    std::vector<Index> fill(ptr.begin(), ptr.end() - 1);
    for (Index i = 0; i < n; ++i)
        if (parent[i] >= 0) ch[fill[parent[i]]++] = i;
}

}  // namespace

double tree_memory_bytes(Index n_nodes, Index n_served) {
    return 8.0 * (6.0 * static_cast<double>(n_nodes) + 2.0 * static_cast<double>(n_nodes)) +
           8.0 * static_cast<double>(n_served);
}

NeuralTree make_tree(const RowMatrixXd& points, const std::vector<std::array<Index, 2>>& segments, Index root,
                     const std::vector<double>& radius, const std::vector<std::int64_t>& served_indptr,
                     const std::vector<std::int64_t>& served) {
    const Index n = points.rows();
    if (points.cols() != 3) throw InputError("tree points must have 3 columns, got " + std::to_string(points.cols()));
    require_at_least("number of tree nodes", n, 2);
    require_memory("neural tree (" + std::to_string(n) + " nodes)",
                   tree_memory_bytes(n, static_cast<Index>(served.size())));
    for (Index i = 0; i < n; ++i)
        for (int k = 0; k < 3; ++k)
            if (!std::isfinite(points(i, k)))
                throw InputError("tree points: " + node_name(i) + " has a non-finite coordinate");
    if (root < 0 || root >= n)
        throw InputError("root = " + std::to_string(root) + " is not a node (0.." + std::to_string(n - 1) + ")");
    const Index ne = static_cast<Index>(segments.size());
    if (!radius.empty() && static_cast<Index>(radius.size()) != ne)
        throw InputError("radius must have one entry per segment (" + std::to_string(ne) + "), got " +
                         std::to_string(radius.size()));
    // Cycles: a segment joining two nodes that are already connected closes one.
    std::vector<Index> uf(n);
    std::iota(uf.begin(), uf.end(), Index(0));
    std::vector<std::vector<std::pair<Index, Index>>> adj(n);  // (neighbour, segment)
    for (Index e = 0; e < ne; ++e) {
        const Index a = segments[e][0], b = segments[e][1];
        if (a < 0 || a >= n || b < 0 || b >= n)
            throw InputError("segment " + std::to_string(e) + " = (" + std::to_string(a) + ", " + std::to_string(b) +
                             ") refers to a node outside 0.." + std::to_string(n - 1));
        if (a == b) throw InputError("segment " + std::to_string(e) + " joins " + node_name(a) + " to itself (a cycle)");
        const Index ra = find_root(uf, a), rb = find_root(uf, b);
        if (ra == rb)
            throw InputError("the tree has a cycle: segment " + std::to_string(e) + " = (" + std::to_string(a) + ", " +
                             std::to_string(b) + ") closes it at " + node_name(b));
        uf[ra] = rb;
        if (!radius.empty() && !(std::isfinite(radius[e]) && radius[e] > 0.0))
            throw InputError("radius of segment " + std::to_string(e) + " (to " + node_name(b) + ") = " +
                             format_number(radius[e]) + " must be positive (the branch area A_b = r^2 > 0)");
        if ((points.row(a) - points.row(b)).norm() == 0.0)
            throw InputError("segment " + std::to_string(e) + " has zero length: " + node_name(b) + " coincides with " +
                             node_name(a));
        adj[a].push_back({b, e});
        adj[b].push_back({a, e});
    }
    NeuralTree t;
    t.points = points;
    t.root = root;
    t.parent.assign(n, -2);
    t.radius.assign(n, 1.0);
    t.path_length.assign(n, 0.0);
    t.parent[root] = -1;
    std::vector<Index> queue{root};
    for (size_t q = 0; q < queue.size(); ++q) {
        const Index i = queue[q];
        for (const auto& [j, e] : adj[i]) {
            if (j == t.parent[i]) continue;
            t.parent[j] = i;
            t.radius[j] = radius.empty() ? 1.0 : radius[e];
            t.path_length[j] = t.path_length[i] + (points.row(i) - points.row(j)).norm();
            queue.push_back(j);
        }
    }
    for (Index i = 0; i < n; ++i)
        if (t.parent[i] == -2)
            throw InputError("the tree is disconnected: " + node_name(i) + " is not connected to the root (" +
                             node_name(root) + ")");
    std::vector<Index> ptr, ch;
    children_csr(t.parent, ptr, ch);
    for (Index i = 0; i < n; ++i)
        if (i != root && ptr[i + 1] == ptr[i]) t.endings.push_back(i);
    const Index nend = static_cast<Index>(t.endings.size());
    if (served_indptr.empty()) {
        if (!served.empty()) throw InputError("served is given without served_indptr");
        t.served_indptr.assign(nend + 1, 0);
    } else {
        if (static_cast<Index>(served_indptr.size()) != nend + 1)
            throw InputError("served_indptr must have one entry per ending plus one (" + std::to_string(nend + 1) +
                             "), got " + std::to_string(served_indptr.size()));
        if (served_indptr[0] != 0 || served_indptr.back() != static_cast<std::int64_t>(served.size()))
            throw InputError("served_indptr must start at 0 and end at the length of served (" +
                             std::to_string(served.size()) + ")");
        for (Index k = 0; k < nend; ++k)
            if (served_indptr[k + 1] < served_indptr[k])
                throw InputError("served_indptr must be non-decreasing (ending at " + node_name(t.endings[k]) + ")");
        for (auto s : served)
            if (s < 0) throw InputError("served point indices must be >= 0, got " + std::to_string(s));
        t.served_indptr = served_indptr;
        t.served = served;
    }
    return t;
}

// --------------------------------------------------------------- resampling

TreeGrid resample_tree(const NeuralTree& t, double dx) {
    require_positive("dx", dx);
    const Index n = t.size();
    std::vector<Index> ptr, ch;
    children_csr(t.parent, ptr, ch);
    // Special nodes: root, degree != 2, radius changes along a chain.
    std::vector<Index> special(n, -1);
    Index ns = 0;
    for (Index i = 0; i < n; ++i) {
        const Index nc = ptr[i + 1] - ptr[i];
        bool sp = i == t.root || nc != 1;
        if (!sp && t.radius[ch[ptr[i]]] != t.radius[i]) sp = true;
        if (sp) special[i] = ns++;
    }
    TreeGrid g;
    g.dx = dx;
    g.n_special = ns;
    // Branches and their sizes first (memory check before the positions).
    struct Chain {
        std::vector<Index> path;
    };
    std::vector<Chain> chains;
    double total = static_cast<double>(ns);
    for (Index s = 0; s < n; ++s) {
        if (special[s] < 0) continue;
        for (Index k = ptr[s]; k < ptr[s + 1]; ++k) {
            Chain c;
            c.path.push_back(s);
            Index j = ch[k];
            while (true) {
                c.path.push_back(j);
                if (special[j] >= 0) break;
                j = ch[ptr[j]];
            }
            TreeGridBranch b;
            b.start = special[s];
            b.end = special[j];
            b.area = t.radius[c.path[1]] * t.radius[c.path[1]];
            b.length = t.path_length[j] - t.path_length[s];
            b.n_intervals = std::max<Index>(1, step_count(b.length, dx, "branch length / dx"));
            b.h = b.length / static_cast<double>(b.n_intervals);
            total += static_cast<double>(b.n_intervals - 1);
            g.branches.push_back(b);
            chains.push_back(std::move(c));
        }
    }
    require_memory("resampled tree grid (" + format_number(total) + " nodes at dx = " + format_number(dx) + ")",
                   8.0 * total * 9.0);
    const Index m = static_cast<Index>(total);
    g.positions.resize(m, 3);
    g.tree_node.assign(m, -1);
    g.branch_of.assign(m, -1);
    for (Index i = 0; i < n; ++i)
        if (special[i] >= 0) {
            g.positions.row(special[i]) = t.points.row(i);
            g.tree_node[special[i]] = i;
        }
    g.root = special[t.root];
    for (Index e : t.endings) g.endings.push_back(special[e]);
    Index next = ns;
    g.edges.reserve(2 * static_cast<size_t>(m));
    for (size_t bi = 0; bi < g.branches.size(); ++bi) {
        auto& b = g.branches[bi];
        const auto& path = chains[bi].path;
        Index prev = b.start;
        if (b.n_intervals > 1) b.first_interior = next;
        size_t seg = 1;  // current polyline segment path[seg-1] -> path[seg]
        const double s0 = t.path_length[path[0]];
        for (Index k = 1; k < b.n_intervals; ++k) {
            const double s = s0 + static_cast<double>(k) * b.h;
            while (seg + 1 < path.size() && t.path_length[path[seg]] < s) ++seg;
            const double sa = t.path_length[path[seg - 1]], sb = t.path_length[path[seg]];
            const double f = sb > sa ? std::clamp((s - sa) / (sb - sa), 0.0, 1.0) : 0.0;
            g.positions.row(next) = (1.0 - f) * t.points.row(path[seg - 1]) + f * t.points.row(path[seg]);
            g.branch_of[next] = static_cast<Index>(bi);
            g.edges.push_back(prev);
            g.edges.push_back(next);
            prev = next++;
        }
        g.edges.push_back(prev);
        g.edges.push_back(b.end);
    }
    return g;
}

// --------------------------------------------------------------- the solver

namespace {

/// The tree in the solver's work layout: the special nodes first, then for
/// each branch a block [ghost start, interior 1..n-1, ghost end].
struct Layout {
    Index n_work = 0;
    std::vector<Index> offset;          ///< per branch: index of its start ghost
    std::vector<Index> grid_to_work;    ///< per grid node
    // Special-node couplings (CSR): neighbour work index and coefficient.
    std::vector<Index> cptr, cnbr;
    std::vector<double> ccoef;
    /// dt c1/h_b^2 per work slot of the branch blocks (index - n_special), for the
    /// one fused pass over all branch interiors (ghost slots get their branch's value).
    std::vector<double> kn;
    /// Ghost copies x[ghost_dst[k]] = x[ghost_src[k]] (two per branch), in one compact list.
    std::vector<Index> ghost_dst, ghost_src;
};

/// Per special node: the area of the branch into it (the root: its largest branch); the junction
/// capacitance is junction_area times this (1 for unit areas: the SPEC's A exactly).
std::vector<double> junction_capacity(const TreeGrid& g) {
    std::vector<double> cap(g.n_special, 0.0);
    for (const auto& br : g.branches) {
        cap[br.end] = br.area;
        if (br.start == g.root) cap[br.start] = std::max(cap[br.start], br.area);
    }
    return cap;
}

Layout make_layout(const FhnParameters& p, const TreeGrid& g, double area) {
    Layout L;
    const Index ns = g.n_special;
    const Index nb = static_cast<Index>(g.branches.size());
    L.offset.resize(nb);
    Index off = ns;
    for (Index b = 0; b < nb; ++b) {
        L.offset[b] = off;
        off += g.branches[b].n_intervals + 1;
    }
    L.n_work = off;
    for (Index b = 0; b < nb; ++b) {
        L.ghost_dst.push_back(L.offset[b]);
        L.ghost_src.push_back(g.branches[b].start);
        L.ghost_dst.push_back(L.offset[b] + g.branches[b].n_intervals);
        L.ghost_src.push_back(g.branches[b].end);
    }
    L.grid_to_work.resize(g.size());
    for (Index i = 0; i < ns; ++i) L.grid_to_work[i] = i;
    for (Index b = 0; b < nb; ++b) {
        const auto& br = g.branches[b];
        for (Index k = 1; k < br.n_intervals; ++k) L.grid_to_work[br.first_interior + k - 1] = L.offset[b] + k;
    }
    // Incident branch ends of each special node.
    std::vector<std::vector<std::pair<Index, Index>>> inc(ns);  // (branch, side 0 = start / 1 = end)
    for (Index b = 0; b < nb; ++b) {
        inc[g.branches[b].start].push_back({b, 0});
        inc[g.branches[b].end].push_back({b, 1});
    }
    const std::vector<double> cap = junction_capacity(g);
    L.cptr.assign(ns + 1, 0);
    for (Index s = 0; s < ns; ++s) {
        const bool free_end = inc[s].size() == 1;
        for (const auto& [b, side] : inc[s]) {
            const auto& br = g.branches[b];
            Index nbr;
            if (br.n_intervals >= 2)
                nbr = side == 0 ? L.offset[b] + 1 : L.offset[b] + br.n_intervals - 1;
            else
                nbr = side == 0 ? br.end : br.start;
            // Free end: Neumann ghost c1 2 (V_1 - V_0)/h^2. Junction (eq 8.3): c1 A_b (V_nb - V_O)/(A h_b).
            const double coef = free_end ? 2.0 * p.c1 / (br.h * br.h) : p.c1 * br.area / (area * cap[s] * br.h);
            L.cnbr.push_back(nbr);
            L.ccoef.push_back(coef);
        }
        L.cptr[s + 1] = static_cast<Index>(L.cnbr.size());
    }
    return L;
}

void set_step(Layout& L, const FhnParameters& p, const TreeGrid& g, double dt) {
    L.kn.assign(L.n_work - g.n_special, 0.0);
    for (size_t b = 0; b < g.branches.size(); ++b) {
        const auto& br = g.branches[b];
        const double kn = dt * p.c1 / (br.h * br.h);
        for (Index k = 0; k <= br.n_intervals; ++k) L.kn[L.offset[b] + k - g.n_special] = kn;
    }
}

inline std::uint64_t non_finite_bits(double x) {  // sign bit set iff x is Inf or NaN (as in the cable kernel)
    std::uint64_t u;
    std::memcpy(&u, &x, sizeof u);
    return (u & 0x7ff0000000000000ULL) + 0x0010000000000000ULL;
}

/// The FTCS interior update of eq 4.36 over the work slots [begin, end) in one
/// pass, with the per-slot kn = dt c1/h^2 of its branch (ghost slots are
/// updated too and overwritten before they are read). Returns true if a new V
/// is non-finite.
bool interior_pass(const FhnParameters& p, double dt, const double* __restrict kn, const double* __restrict v,
                   const double* __restrict w, double* __restrict vo, double* __restrict wo, Index begin, Index end) {
    const double k0 = 1.0 + dt * p.c2, kc = -dt * p.c3 / 3.0, kw = dt * p.c4;
    const double ws = 1.0 - dt * p.b / p.c5, wv = -dt / p.c5, w0 = dt * p.a / p.c5;
    std::uint64_t bad = 0;
    for (Index m = begin; m < end; ++m) {
        const double vm = v[m], k = kn[m];
        const double out = (k0 - 2.0 * k) * vm + k * (v[m - 1] + v[m + 1]) + kc * (vm * vm * vm) + kw * w[m];
        vo[m] = out;
        wo[m] = ws * w[m] + wv * vm + w0;
        bad |= non_finite_bits(out);
    }
    return (bad & 0x8000000000000000ULL) != 0;
}

/// One FTCS step x -> y in the work layout. Returns the work index of the
/// first non-finite new V, or -1.
Index tree_step(const FhnParameters& p, const TreeGrid& g, const Layout& L, double dt, double* x, double* xw,
                double* y, double* yw, Index source_node, double source) {
    const Index nb = static_cast<Index>(g.branches.size());
    const Index ng = static_cast<Index>(L.ghost_dst.size());
    for (Index k = 0; k < ng; ++k) x[L.ghost_dst[k]] = x[L.ghost_src[k]];
    Index bad = -1;
    const Index ns = g.n_special;
    // Branch blocks start at ns (a ghost) and end at n_work - 1 (a ghost): update the slots between.
    if (interior_pass(p, dt, L.kn.data() - ns, x, xw, y, yw, ns + 1, L.n_work - 1)) {
        for (Index b = 0; b < nb && bad < 0; ++b)
            for (Index k = 1; k < g.branches[b].n_intervals; ++k)
                if (!std::isfinite(y[L.offset[b] + k])) {
                    bad = L.offset[b] + k;
                    break;
                }
    }
    for (Index s = 0; s < g.n_special; ++s) {
        const double vs = x[s], ws = xw[s];
        double flux = 0.0;
        for (Index k = L.cptr[s]; k < L.cptr[s + 1]; ++k) flux += L.ccoef[k] * (x[L.cnbr[k]] - vs);
        double vn = vs + dt * (flux + fhn_reaction(p, vs, ws));
        if (s == source_node) vn += dt * source;
        y[s] = vn;
        yw[s] = ws + dt * fhn_recovery(p, vs, ws);
        if (!std::isfinite(vn) && bad < 0) bad = s;
    }
    return bad;
}

Index work_to_grid(const TreeGrid& g, const Layout& L, Index w) {
    if (w < g.n_special) return w;
    const auto it = std::upper_bound(L.offset.begin(), L.offset.end(), w);
    const Index b = static_cast<Index>(it - L.offset.begin()) - 1;
    const Index k = w - L.offset[b];
    return g.branches[b].first_interior + k - 1;
}

}  // namespace

TreeBound tree_stability_bound(const FhnParameters& p, const TreeGrid& g, double area, double v_lo, double v_hi) {
    validate(p);
    require_positive("junction_area", area);
    const double fp = max_abs_reaction_derivative(p, v_lo, v_hi);
    TreeBound tb;
    tb.cable_dt = INFINITY;
    tb.junction_dt = INFINITY;
    for (size_t b = 0; b < g.branches.size(); ++b) {
        const double d = ftcs_stability_bound(p.c1, g.branches[b].h, fp);
        if (d < tb.cable_dt) {
            tb.cable_dt = d;
            tb.cable_branch = static_cast<Index>(b);
        }
    }
    std::vector<double> rate(g.n_special, 0.0);
    std::vector<int> degree(g.n_special, 0);
    const std::vector<double> cap = junction_capacity(g);
    for (const auto& br : g.branches) {
        for (Index s : {br.start, br.end}) {
            rate[s] += p.c1 * br.area / (area * cap[s] * br.h);
            ++degree[s];
        }
    }
    for (Index s = 0; s < g.n_special; ++s) {
        if (degree[s] < 2) continue;  // free end: covered by its branch's cable bound
        const double r = rate[s] + fp;
        const double d = r > 0.0 ? 2.0 / r : INFINITY;
        if (d < tb.junction_dt) {
            tb.junction_dt = d;
            tb.junction_node = s;
        }
    }
    tb.junction = tb.junction_dt < tb.cable_dt;
    tb.dt = std::min(tb.cable_dt, tb.junction_dt);
    tb.where = tb.junction ? tb.junction_node : tb.cable_branch;
    return tb;
}

void validate(const FhnParameters& p, const TreeOptions& o, const TreeGrid& g) {
    validate(p);
    require_positive("dt", o.dt);
    require_positive("junction_area", o.junction_area);
    step_count(o.t_end, o.dt, "t_end");
    step_count(o.stimulus_duration, o.dt, "stimulus_duration");
    require_finite("stimulus_current", o.stimulus_current);
    if (!(std::abs(o.stimulus_current) <= kMaxFhnStimulus))
        throw InputError("stimulus_current = " + format_number(o.stimulus_current) + " is outside [" +
                         format_number(-kMaxFhnStimulus) + ", " + format_number(kMaxFhnStimulus) + "] (model units)");
    {
        const Index n_total = step_count(o.t_end, o.dt, "t_end");
        for (size_t k = 0; k < o.stimulus_onsets.size(); ++k) {
            const double t = o.stimulus_onsets[k];
            const std::string name = "stimulus_onsets[" + std::to_string(k) + "]";
            if (!std::isfinite(t) || t < 0.0)
                throw InputError(name + " = " + format_number(t) + " must be a finite time >= 0");
            if (k > 0 && !(t > o.stimulus_onsets[k - 1]))
                throw InputError("stimulus_onsets must be strictly increasing: " + name + " = " + format_number(t) +
                                 " follows " + format_number(o.stimulus_onsets[k - 1]));
            if (!(t < o.t_end) || step_count(t, o.dt, name) >= n_total)
                throw InputError(name + " = " + format_number(t) + " is not before t_end = " + format_number(o.t_end) +
                                 " (the pulse would never be applied)");
        }
    }
    require_finite("v_initial", o.v_initial);
    require_finite("w_initial", o.w_initial);
    require_finite("arrival_level", o.arrival_level);
    CrossingOptions c;
    c.level = o.nmj_threshold;
    c.has_rearm_level = true;
    c.rearm_level = o.nmj_rearm;
    c.refractory = o.nmj_refractory;
    try {
        validate(c);
    } catch (const InputError& e) {
        throw InputError(std::string("NMJ detector: ") + e.what() + " (nmj_threshold, nmj_rearm, nmj_refractory)");
    }
    require_at_least("record_every", o.record_every, 1);
    for (Index q : o.probe_nodes)
        if (q < 0 || q >= g.size())
            throw InputError("probe_nodes: grid node " + std::to_string(q) + " is outside 0.." +
                             std::to_string(g.size() - 1));
    if (g.branches.empty()) throw InputError("the tree grid has no branches");
    if (!o.allow_unstable) {
        const TreeBound tb = tree_stability_bound(p, g, o.junction_area, o.bound_v_lo, o.bound_v_hi);
        if (o.dt > tb.dt) {
            std::string where;
            if (tb.junction) {
                where = "the junction bound dt (c1 sum_b A_b/(A h_b) + max|f'|) <= 2 at grid node " +
                        std::to_string(tb.junction_node) + " (A = junction_area = " + format_number(o.junction_area) +
                        ") gives dt <= " + format_number(tb.junction_dt);
            } else {
                where = "the cable bound 2/(4 c1/h^2 + max|f'|) of branch " + std::to_string(tb.cable_branch) +
                        " (h = " + format_number(g.branches[tb.cable_branch].h) + ") gives dt <= " +
                        format_number(tb.cable_dt);
            }
            throw StabilityError("tree FTCS time step dt = " + format_number(o.dt) + " exceeds the stability bound: " +
                                 where + " (cable bound " + format_number(tb.cable_dt) + ", junction bound " +
                                 format_number(tb.junction_dt) + "); a stable choice is dt = " +
                                 format_number(0.99 * tb.dt) + ", or pass allow_unstable=True");
        }
    }
}

double tree_run_memory_bytes(const TreeOptions& o, const TreeGrid& g) {
    const double N = static_cast<double>(step_count(o.t_end, o.dt, "t_end"));
    const double m = static_cast<double>(g.size()) + 2.0 * static_cast<double>(g.branches.size());
    const double records = std::floor(N / static_cast<double>(std::max<Index>(o.record_every, 1))) + 1.0;
    return 8.0 * m * 10.0 + 8.0 * records * (static_cast<double>(o.probe_nodes.size()) + 1.0);
}

TreeResult solve_tree_fhn(const FhnParameters& p, const TreeGrid& g, const TreeOptions& o, const ProgressFn& progress) {
    validate(p, o, g);
    require_memory("FHN tree run (" + std::to_string(g.size()) + " nodes, " + std::to_string(o.probe_nodes.size()) +
                       " probes)",
                   tree_run_memory_bytes(o, g));
    Layout L = make_layout(p, g, o.junction_area);
    set_step(L, p, g, o.dt);
    TreeResult res;
    const Index N = res.n_steps = step_count(o.t_end, o.dt, "t_end");
    res.stimulus_steps = step_count(o.stimulus_duration, o.dt, "stimulus_duration");
    // Onset steps of the root stimulus train (validated strictly increasing; empty: one pulse at 0).
    std::vector<Index> onset_steps;
    for (size_t k = 0; k < o.stimulus_onsets.size(); ++k)
        onset_steps.push_back(step_count(o.stimulus_onsets[k], o.dt, "stimulus_onsets"));
    if (onset_steps.empty()) onset_steps.push_back(0);
    res.n_stimuli = static_cast<Index>(onset_steps.size());
    size_t next_onset = 0;  // onset_steps[next_onset - 1] is the latest onset <= step
    const Index nw = L.n_work;
    std::vector<double> x(nw, o.v_initial), xw(nw, o.w_initial), y(nw, o.v_initial), yw(nw, o.w_initial);

    CrossingOptions ca;
    ca.level = o.arrival_level;
    ca.direction = CrossingDirection::Down;
    ca.interpolate = o.interpolate;
    ca.max_events = 1;
    CrossingDetector arrival(nw, ca);
    CrossingOptions cn;
    cn.level = o.nmj_threshold;
    cn.direction = CrossingDirection::Down;
    cn.has_rearm_level = true;
    cn.rearm_level = o.nmj_rearm;
    cn.refractory = o.nmj_refractory;
    const Index ne = static_cast<Index>(g.endings.size());
    CrossingDetector nmj(ne, cn);
    std::vector<double> vend(ne);
    auto feed = [&](double t) {
        arrival.update(t, x.data());
        for (Index k = 0; k < ne; ++k) vend[k] = x[g.endings[k]];
        nmj.update(t, vend.data());
    };
    const Index np = static_cast<Index>(o.probe_nodes.size());
    std::vector<double> probes;
    auto record = [&](Index step) {
        res.probe_t.push_back(static_cast<double>(step) * o.dt);
        for (Index j = 0; j < np; ++j) probes.push_back(x[L.grid_to_work[o.probe_nodes[j]]]);
    };
    feed(0.0);
    record(0);
    Index done = 0;
    for (Index step = 0; step < N; ++step) {
        if (interrupt_requested()) {
            clear_interrupt();
            res.interrupted = true;
            break;
        }
        while (next_onset < onset_steps.size() && onset_steps[next_onset] <= step) ++next_onset;
        // On iff the latest onset so far started less than Ts ago (equal durations: it ends last).
        const bool on = next_onset > 0 && step < onset_steps[next_onset - 1] + res.stimulus_steps;
        const Index bad = tree_step(p, g, L, o.dt, x.data(), xw.data(), y.data(), yw.data(), on ? g.root : -1,
                                    on ? o.stimulus_current : 0.0);
        if (bad >= 0) {
            if (o.allow_unstable) {
                res.diverged_at_step = step + 1;
                break;
            }
            const Index gi = work_to_grid(g, L, bad);
            const auto pos = g.positions.row(gi);
            throw NumericalError("tree FTCS: V turned non-finite at step " + std::to_string(step + 1) + " (t = " +
                                 format_number((step + 1) * o.dt) + "), grid node " + std::to_string(gi) + " at (" +
                                 format_number(pos(0)) + ", " + format_number(pos(1)) + ", " + format_number(pos(2)) +
                                 "); reduce dt = " + format_number(o.dt));
        }
        x.swap(y);
        xw.swap(yw);
        done = step + 1;
        feed(static_cast<double>(done) * o.dt);
        if (done % o.record_every == 0) record(done);
        if (progress && done % 256 == 0 && !progress(static_cast<long>(done), static_cast<long>(N))) break;
    }
    res.steps_done = done;
    const Index m = g.size();
    res.arrival = VectorXd::Constant(m, NAN);
    for (const auto& e : arrival.events()) {
        // Ghost slots repeat the special nodes: only real nodes count.
        if (e.signal >= g.n_special) {
            const Index b = static_cast<Index>(std::upper_bound(L.offset.begin(), L.offset.end(), e.signal) -
                                               L.offset.begin()) - 1;
            const Index k = e.signal - L.offset[b];
            if (k == 0 || k == g.branches[b].n_intervals) continue;
        }
        res.arrival[work_to_grid(g, L, e.signal)] = e.coordinate;
    }
    for (const auto& e : nmj.events()) {
        res.nmj_ending.push_back(e.signal);
        res.nmj_time.push_back(e.coordinate);
    }
    const Index nrec = static_cast<Index>(res.probe_t.size());
    res.probe_v.resize(nrec, np);
    for (Index r = 0; r < nrec; ++r)
        for (Index j = 0; j < np; ++j) res.probe_v(r, j) = probes[static_cast<size_t>(r * np + j)];
    res.v_final.resize(m);
    res.w_final.resize(m);
    for (Index i = 0; i < m; ++i) {
        res.v_final[i] = x[L.grid_to_work[i]];
        res.w_final[i] = xw[L.grid_to_work[i]];
    }
    return res;
}

Index tree_fhn_advance(const FhnParameters& p, const TreeGrid& g, double dt, double area, double* v, double* w,
                       Index n_steps) {
    validate(p);
    require_positive("dt", dt);
    require_positive("junction_area", area);
    require_at_least("n_steps", n_steps, 0);
    Layout L = make_layout(p, g, area);
    set_step(L, p, g, dt);
    std::vector<double> x(L.n_work), xw(L.n_work), y(L.n_work), yw(L.n_work);
    for (Index i = 0; i < g.size(); ++i) {
        x[L.grid_to_work[i]] = v[i];
        xw[L.grid_to_work[i]] = w[i];
    }
    Index done = 0;
    for (; done < n_steps; ++done) {
        if (interrupt_requested()) {
            clear_interrupt();
            break;
        }
        const Index bad = tree_step(p, g, L, dt, x.data(), xw.data(), y.data(), yw.data(), -1, 0.0);
        if (bad >= 0)
            throw NumericalError("tree FTCS: V turned non-finite at step " + std::to_string(done + 1) +
                                 ", grid node " + std::to_string(work_to_grid(g, L, bad)));
        x.swap(y);
        xw.swap(yw);
    }
    for (Index i = 0; i < g.size(); ++i) {
        v[i] = x[L.grid_to_work[i]];
        w[i] = xw[L.grid_to_work[i]];
    }
    return done;
}

}  // namespace myoscale::excitation
