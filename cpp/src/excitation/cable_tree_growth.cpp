// Monte-Carlo neural-tree growth (SPEC.md §2.2) with numpy's PCG64 stream
// reproduced bit for bit. See cable_tree.hpp.
#include <algorithm>
#include <cmath>
#include <deque>
#include <string>
#include <unordered_map>

#include "myoscale/core/errors.hpp"
#include "myoscale/core/interrupt.hpp"
#include "myoscale/core/memory.hpp"
#include "myoscale/core/validate.hpp"
#include "myoscale/excitation/cable_tree.hpp"

namespace myoscale::excitation {

// ----------------------------------------------------------------- PCG64

namespace {
using u128 = unsigned __int128;
constexpr u128 kPcgMult = (static_cast<u128>(0x2360ED051FC65DA4ULL) << 64) | 0x4385DF649FCCF645ULL;
}  // namespace

Pcg64::Pcg64(std::uint64_t state_hi, std::uint64_t state_lo, std::uint64_t inc_hi, std::uint64_t inc_lo,
             bool has_uint32, std::uint32_t uinteger)
    : state_((static_cast<u128>(state_hi) << 64) | state_lo),
      inc_((static_cast<u128>(inc_hi) << 64) | inc_lo),
      has_uint32_(has_uint32),
      uinteger_(uinteger) {}

std::uint64_t Pcg64::next64() {
    // numpy pcg64_random_r: step the LCG, then the XSL-RR output of the new state.
    state_ = state_ * kPcgMult + inc_;
    const std::uint64_t hi = static_cast<std::uint64_t>(state_ >> 64), lo = static_cast<std::uint64_t>(state_);
    const unsigned rot = static_cast<unsigned>(state_ >> 122);
    const std::uint64_t x = hi ^ lo;
    return (x >> rot) | (x << ((64u - rot) & 63u));
}

std::uint32_t Pcg64::next32() {
    // numpy pcg64_next32: the upper half of a 64-bit draw is buffered for the next call.
    if (has_uint32_) {
        has_uint32_ = false;
        return uinteger_;
    }
    const std::uint64_t next = next64();
    has_uint32_ = true;
    uinteger_ = static_cast<std::uint32_t>(next >> 32);
    return static_cast<std::uint32_t>(next & 0xffffffffULL);
}

double Pcg64::next_double() { return static_cast<double>(next64() >> 11) * (1.0 / 9007199254740992.0); }

double Pcg64::uniform(double low, double high) { return low + (high - low) * next_double(); }

std::uint64_t Pcg64::bounded(std::uint64_t rng) {
    // numpy random_bounded_uint64(off = 0, rng, mask, use_masked = false): Lemire's method.
    if (rng == 0) return 0;
    if (rng <= 0xffffffffULL) {
        if (rng == 0xffffffffULL) return next32();
        const std::uint32_t r32 = static_cast<std::uint32_t>(rng), excl = r32 + 1u;
        std::uint64_t m = static_cast<std::uint64_t>(next32()) * excl;
        std::uint32_t left = static_cast<std::uint32_t>(m & 0xffffffffULL);
        if (left < excl) {
            const std::uint32_t threshold = (0xffffffffu - r32) % excl;
            while (left < threshold) {
                m = static_cast<std::uint64_t>(next32()) * excl;
                left = static_cast<std::uint32_t>(m & 0xffffffffULL);
            }
        }
        return m >> 32;
    }
    if (rng == ~0ULL) return next64();
    const std::uint64_t excl = rng + 1;
    u128 m = static_cast<u128>(next64()) * excl;
    std::uint64_t left = static_cast<std::uint64_t>(m);
    if (left < excl) {
        const std::uint64_t threshold = (~0ULL - rng) % excl;
        while (left < threshold) {
            m = static_cast<u128>(next64()) * excl;
            left = static_cast<std::uint64_t>(m);
        }
    }
    return static_cast<std::uint64_t>(m >> 64);
}

std::array<std::int64_t, 2> Pcg64::choice2(std::int64_t n) {
    // Generator.choice(n, 2, replace=False): Floyd's algorithm over j = n-2, n-1
    // (numpy takes the tail-shuffle branch only when size > n // 50), then the
    // shuffle of the two results (one bounded draw on [0, 1]).
    if (n < 2) throw InputError("choice2: need a population of at least 2, got " + std::to_string(n));
    std::array<std::int64_t, 2> idx{};
    const auto a = static_cast<std::int64_t>(bounded(static_cast<std::uint64_t>(n - 2)));
    const auto b = static_cast<std::int64_t>(bounded(static_cast<std::uint64_t>(n - 1)));
    idx[0] = a;
    idx[1] = b != a ? b : n - 1;
    const auto j = static_cast<std::size_t>(bounded(1));
    std::swap(idx[j], idx[1]);
    return idx;
}

std::array<std::uint64_t, 4> Pcg64::state() const {
    return {static_cast<std::uint64_t>(state_ >> 64), static_cast<std::uint64_t>(state_),
            static_cast<std::uint64_t>(inc_ >> 64), static_cast<std::uint64_t>(inc_)};
}

// --------------------------------------------------------------- geometry

namespace {

using V3 = std::array<double, 3>;

inline V3 sub(const V3& a, const V3& b) { return {a[0] - b[0], a[1] - b[1], a[2] - b[2]}; }
inline V3 add(const V3& a, const V3& b) { return {a[0] + b[0], a[1] + b[1], a[2] + b[2]}; }
inline V3 scale(const V3& a, double s) { return {a[0] * s, a[1] * s, a[2] * s}; }
inline double dot(const V3& a, const V3& b) { return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]; }
inline V3 cross(const V3& a, const V3& b) {
    return {a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]};
}
inline double norm(const V3& a) { return std::sqrt(dot(a, a)); }

/// e2, e3 of the triad built from the unit u as in §1.5: e2 = normalised
/// u x (global axis least aligned with u; ties to the first), e3 = u x e2.
void triad(const V3& u, V3& e2, V3& e3) {
    int k = 0;
    for (int i = 1; i < 3; ++i)
        if (std::abs(u[i]) < std::abs(u[k])) k = i;
    V3 axis{0.0, 0.0, 0.0};
    axis[k] = 1.0;
    e2 = cross(u, axis);
    e2 = scale(e2, 1.0 / norm(e2));
    e3 = cross(u, e2);
}

/// Rodrigues rotation of v about the unit axis k by angle a.
V3 rotate(const V3& v, const V3& k, double a) {
    const double c = std::cos(a), s = std::sin(a);
    const V3 kv = cross(k, v);
    const double kd = dot(k, v) * (1.0 - c);
    return {v[0] * c + kv[0] * s + k[0] * kd, v[1] * c + kv[1] * s + k[1] * kd, v[2] * c + kv[2] * s + k[2] * kd};
}

/// Clip the unit w into the cone of half-angle theta about the unit p
/// (rotate in the plane of p and w).
V3 clip_cone(const V3& w, const V3& p, double theta) {
    const double c = dot(w, p);
    if (c >= std::cos(theta)) return w;
    V3 q = sub(w, scale(p, c));
    const double nq = norm(q);
    if (nq < 1e-12) {
        V3 e3;
        triad(p, q, e3);
    } else {
        q = scale(q, 1.0 / nq);
    }
    return add(scale(p, std::cos(theta)), scale(q, std::sin(theta)));
}

/// Uniform hash grid of segments (cell = l, segments at most l long).
class SegmentGrid {
public:
    explicit SegmentGrid(double cell) : h_(cell) {}
    void insert(Index id, const V3& a, const V3& b) {
        cells(a, b, 0.0, [&](std::uint64_t key) {
            map_[key].push_back(id);
            return true;
        });
    }
    /// Visit each segment whose cells meet the box of [a, b] padded by pad,
    /// once; visit returns false to stop early.
    template <class F>
    void query(const V3& a, const V3& b, double pad, F&& visit) {
        ++stamp_;
        cells(a, b, pad, [&](std::uint64_t key) {
            const auto it = map_.find(key);
            if (it == map_.end()) return true;
            for (Index id : it->second) {
                if (static_cast<size_t>(id) >= seen_.size()) seen_.resize(2 * static_cast<size_t>(id) + 16, 0);
                if (seen_[id] == stamp_) continue;
                seen_[id] = stamp_;
                if (!visit(id)) return false;
            }
            return true;
        });
    }

private:
    /// Call f(key) for the cells of the padded box until it returns false.
    template <class F>
    void cells(const V3& a, const V3& b, double pad, F&& f) const {
        std::int64_t lo[3], hi[3];
        for (int k = 0; k < 3; ++k) {
            lo[k] = static_cast<std::int64_t>(std::floor((std::min(a[k], b[k]) - pad) / h_));
            hi[k] = static_cast<std::int64_t>(std::floor((std::max(a[k], b[k]) + pad) / h_));
        }
        for (std::int64_t i = lo[0]; i <= hi[0]; ++i)
            for (std::int64_t j = lo[1]; j <= hi[1]; ++j)
                for (std::int64_t k = lo[2]; k <= hi[2]; ++k) {
                    const std::uint64_t key = (static_cast<std::uint64_t>(i) * 0x9E3779B97F4A7C15ULL) ^
                                              (static_cast<std::uint64_t>(j) * 0xC2B2AE3D27D4EB4FULL) ^
                                              (static_cast<std::uint64_t>(k) * 0x165667B19E3779F9ULL);
                    if (!f(key)) return;
                }
    }
    double h_;
    std::unordered_map<std::uint64_t, std::vector<Index>> map_;
    std::vector<std::uint32_t> seen_;
    std::uint32_t stamp_ = 0;
};

}  // namespace

double segment_distance(const double* p1, const double* q1, const double* p2, const double* q2) {
    // Closest points of two segments (Ericson, Real-Time Collision Detection §5.1.9).
    const V3 P1{p1[0], p1[1], p1[2]}, Q1{q1[0], q1[1], q1[2]}, P2{p2[0], p2[1], p2[2]}, Q2{q2[0], q2[1], q2[2]};
    const V3 d1 = sub(Q1, P1), d2 = sub(Q2, P2), r = sub(P1, P2);
    const double a = dot(d1, d1), e = dot(d2, d2), f = dot(d2, r);
    const double eps = 1e-300;
    double s, t;
    if (a <= eps && e <= eps) return norm(r);
    if (a <= eps) {
        s = 0.0;
        t = std::clamp(f / e, 0.0, 1.0);
    } else {
        const double c = dot(d1, r);
        if (e <= eps) {
            t = 0.0;
            s = std::clamp(-c / a, 0.0, 1.0);
        } else {
            const double b = dot(d1, d2), denom = a * e - b * b;
            s = denom > 0.0 ? std::clamp((b * f - c * e) / denom, 0.0, 1.0) : 0.0;
            t = (b * s + f) / e;
            if (t < 0.0) {
                t = 0.0;
                s = std::clamp(-c / a, 0.0, 1.0);
            } else if (t > 1.0) {
                t = 1.0;
                s = std::clamp((b - c) / a, 0.0, 1.0);
            }
        }
    }
    return norm(sub(add(P1, scale(d1, s)), add(P2, scale(d2, t))));
}

void validate(const GrowthOptions& o) {
    for (int k = 0; k < 3; ++k) {
        require_finite("root", o.root[k]);
        require_finite("direction", o.direction[k]);
    }
    if (!(o.direction[0] != 0.0 || o.direction[1] != 0.0 || o.direction[2] != 0.0))
        throw InputError("direction must be a non-zero vector");
    require_positive("segment_length", o.segment_length);
    require_finite("segment_length", o.segment_length);
    require_finite("theta_max", o.theta_max);
    if (!(o.theta_max > 0.0 && o.theta_max <= 180.0))
        throw InputError("theta_max = " + format_number(o.theta_max) + " degrees is outside (0, 180]");
    require_at_least("n_end", o.n_end, 1);
    require_at_least("max_retries", o.max_retries, 0);
    require_at_least("max_lloyd", o.max_lloyd, 1);
    if (o.has_domain)
        for (int k = 0; k < 3; ++k) {
            require_finite("domain", o.domain_lo[k]);
            require_finite("domain", o.domain_hi[k]);
            if (!(o.domain_lo[k] < o.domain_hi[k]))
                throw InputError("domain must have lo < hi in every coordinate (axis " + std::to_string(k) + ")");
        }
}

namespace {

/// Hash-grid cell in units of l (0.5 and 0.34 measured no faster at 1e5 targets).
constexpr double kCellFactor = 1.0;

struct Tip {
    Index node;
    std::vector<std::int64_t> territory;  ///< ascending target indices
};

}  // namespace

NeuralTree grow_tree(const RowMatrixXd& P, const GrowthOptions& o, Pcg64& rng, GrowthStats* stats) {
    validate(o);
    const Index n = P.rows();
    if (P.cols() != 3) throw InputError("targets must have 3 columns, got " + std::to_string(P.cols()));
    if (n <= o.n_end)
        throw InputError("targets: need more than n_end = " + std::to_string(o.n_end) + " points, got " +
                         std::to_string(n));
    require_memory("tree growth (" + std::to_string(n) + " targets)", 8.0 * static_cast<double>(n) * 40.0);
    for (Index i = 0; i < n; ++i)
        for (int k = 0; k < 3; ++k) {
            if (!std::isfinite(P(i, k)))
                throw InputError("targets: point " + std::to_string(i) + " has a non-finite coordinate");
            if (o.has_domain && !(P(i, k) >= o.domain_lo[k] && P(i, k) <= o.domain_hi[k]))
                throw InputError("targets: point " + std::to_string(i) + " lies outside the domain (axis " +
                                 std::to_string(k) + ": " + format_number(P(i, k)) + " not in [" +
                                 format_number(o.domain_lo[k]) + ", " + format_number(o.domain_hi[k]) + "])");
        }
    {  // coincident targets
        std::vector<Index> order(n);
        for (Index i = 0; i < n; ++i) order[i] = i;
        auto row = [&](Index i) { return std::array<double, 3>{P(i, 0), P(i, 1), P(i, 2)}; };
        std::sort(order.begin(), order.end(), [&](Index a, Index b) { return row(a) < row(b); });
        for (Index k = 1; k < n; ++k)
            if (row(order[k]) == row(order[k - 1]))
                throw InputError("targets: points " + std::to_string(std::min(order[k], order[k - 1])) + " and " +
                                 std::to_string(std::max(order[k], order[k - 1])) + " coincide");
    }
    GrowthStats st;
    const double ell = o.segment_length, theta = o.theta_max * std::acos(-1.0) / 180.0;
    std::vector<V3> pos{o.root};
    std::vector<V3> dir;
    {
        V3 d = o.direction;
        dir.push_back(scale(d, 1.0 / norm(d)));
    }
    std::vector<Index> parent{-1};
    SegmentGrid grid(ell * kCellFactor);
    std::vector<std::pair<Index, std::vector<std::int64_t>>> endings;
    std::deque<Tip> queue;
    {
        Tip t{0, std::vector<std::int64_t>(n)};
        for (Index i = 0; i < n; ++i) t.territory[i] = i;
        queue.push_back(std::move(t));
    }
    auto point = [&](std::int64_t i) { return V3{P(i, 0), P(i, 1), P(i, 2)}; };
    std::vector<std::uint8_t> label, next_label;
    while (!queue.empty()) {
        check_interrupt("tree growth");  // a clock read; the top territories hold all the points
        Tip tip = std::move(queue.front());
        queue.pop_front();
        const auto& T = tip.territory;
        const Index m = static_cast<Index>(T.size());
        if (m <= o.n_end) {
            endings.emplace_back(tip.node, std::move(tip.territory));
            continue;
        }
        // 2-means (step 2).
        const auto c = rng.choice2(m);
        V3 c0 = point(T[c[0]]), c1 = point(T[c[1]]);
        label.assign(m, 0);
        next_label.assign(m, 0);
        bool have = false;
        Index n1 = 0;
        for (int it = 0; it < o.max_lloyd; ++it) {
            if (m > 10000) check_interrupt("tree growth (2-means)");
            ++st.lloyd_iterations;
            n1 = 0;
            for (Index i = 0; i < m; ++i) {
                const V3 x = point(T[i]);
                const V3 a = sub(x, c0), b = sub(x, c1);
                const double d0 = a[0] * a[0] + a[1] * a[1] + a[2] * a[2];
                const double d1 = b[0] * b[0] + b[1] * b[1] + b[2] * b[2];
                next_label[i] = d1 < d0 ? 1 : 0;  // ties go to the first centre
                n1 += next_label[i];
            }
            if (have && next_label == label) break;
            label.swap(next_label);
            have = true;
            if (n1 == 0 || n1 == m) break;
            V3 s0{0.0, 0.0, 0.0}, s1{0.0, 0.0, 0.0};
            for (Index i = 0; i < m; ++i) {
                const V3 x = point(T[i]);
                if (label[i])
                    s1 = add(s1, x);
                else
                    s0 = add(s0, x);
            }
            c0 = {s0[0] / static_cast<double>(m - n1), s0[1] / static_cast<double>(m - n1),
                  s0[2] / static_cast<double>(m - n1)};
            c1 = {s1[0] / static_cast<double>(n1), s1[1] / static_cast<double>(n1), s1[2] / static_cast<double>(n1)};
        }
        n1 = 0;
        for (Index i = 0; i < m; ++i) n1 += label[i];
        std::vector<std::int64_t> A, B;
        if (n1 == 0 || n1 == m) {
            // Empty-cluster rule: median split of the coordinate with the largest spread.
            V3 lo = point(T[0]), hi = lo;
            for (Index i = 1; i < m; ++i) {
                const V3 x = point(T[i]);
                for (int k = 0; k < 3; ++k) {
                    lo[k] = std::min(lo[k], x[k]);
                    hi[k] = std::max(hi[k], x[k]);
                }
            }
            int k = 0;
            for (int q = 1; q < 3; ++q)
                if (hi[q] - lo[q] > hi[k] - lo[k]) k = q;
            if (!(hi[k] - lo[k] > 0.0)) {  // all points coincide: an ending serving T
                endings.emplace_back(tip.node, std::move(tip.territory));
                continue;
            }
            ++st.median_splits;
            std::vector<std::int64_t> order(T.begin(), T.end());
            std::stable_sort(order.begin(), order.end(),
                             [&](std::int64_t a, std::int64_t b) { return P(a, k) < P(b, k); });
            const Index half = (m + 1) / 2;
            A.assign(order.begin(), order.begin() + half);
            B.assign(order.begin() + half, order.end());
            std::sort(A.begin(), A.end());
            std::sort(B.begin(), B.end());
        } else {
            for (Index i = 0; i < m; ++i) (label[i] ? B : A).push_back(T[i]);
        }
        if (B.front() < A.front()) std::swap(A, B);  // cluster order: by lowest point index
        const V3 tp = pos[tip.node], pd = dir[tip.node];
        for (auto* C : {&A, &B}) {
            // Step 3: a child toward the centroid g.
            V3 s{0.0, 0.0, 0.0};
            for (auto i : *C) s = add(s, point(i));
            const double k = static_cast<double>(C->size());
            const V3 g{s[0] / k, s[1] / k, s[2] / k};
            const V3 d = sub(g, tp);
            const double dist = norm(d);
            V3 u;
            double len;
            if (dist > 0.0) {
                u = scale(d, 1.0 / dist);
                len = std::min(ell, dist);
            } else {  // extension: a centroid on the tip grows along the parent direction
                u = pd;
                len = ell;
            }
            V3 e2, e3;
            triad(u, e2, e3);
            bool accepted = false;
            V3 w{}, end{};
            for (int attempt = 0; attempt <= o.max_retries && !accepted; ++attempt) {
                const double a0 = rng.uniform(-theta / 4.0, theta / 4.0);
                const double a1 = rng.uniform(-theta / 4.0, theta / 4.0);
                w = clip_cone(rotate(rotate(u, e2, a0), e3, a1), pd, theta);
                end = add(tp, scale(w, len));
                // Step 4: distance to the existing segments, except the parent and siblings.
                bool near = false;  // some segment closer than l/4: stop at the first
                V3 blo, bhi;           // the candidate's box padded by l/4: a cheap pre-filter
                for (int k = 0; k < 3; ++k) {
                    blo[k] = std::min(tp[k], end[k]) - ell / 4.0;
                    bhi[k] = std::max(tp[k], end[k]) + ell / 4.0;
                }
                grid.query(tp, end, ell / 4.0, [&](Index id) {
                    if (id == tip.node || parent[id] == tip.node) return true;
                    const V3 &a = pos[parent[id]], &b = pos[id];
                    for (int k = 0; k < 3; ++k)
                        if (std::max(a[k], b[k]) < blo[k] || std::min(a[k], b[k]) > bhi[k]) return true;
                    near = segment_distance(tp.data(), end.data(), pos[parent[id]].data(), pos[id].data()) < ell / 4.0;
                    return !near;
                });
                accepted = !near;
                if (!accepted) ++st.rejected;
            }
            if (!accepted) {
                ++st.straight;
                w = u;
                end = add(tp, scale(u, len));
            }
            const Index child = static_cast<Index>(pos.size());
            pos.push_back(end);
            dir.push_back(w);
            parent.push_back(tip.node);
            grid.insert(child, tp, end);
            queue.push_back(Tip{child, std::move(*C)});
        }
    }
    // Assemble the tree (endings ascending by node; served CSR in that order).
    const Index nn = static_cast<Index>(pos.size());
    RowMatrixXd pts(nn, 3);
    std::vector<std::array<Index, 2>> segs;
    segs.reserve(nn - 1);
    for (Index i = 0; i < nn; ++i) {
        for (int k = 0; k < 3; ++k) pts(i, k) = pos[i][k];
        if (parent[i] >= 0) segs.push_back({parent[i], i});
    }
    std::sort(endings.begin(), endings.end(), [](const auto& a, const auto& b) { return a.first < b.first; });
    std::vector<std::int64_t> indptr{0}, served;
    served.reserve(n);
    for (auto& e : endings) {
        served.insert(served.end(), e.second.begin(), e.second.end());
        indptr.push_back(static_cast<std::int64_t>(served.size()));
    }
    if (stats) *stats = st;
    return make_tree(pts, segs, 0, {}, indptr, served);
}

}  // namespace myoscale::excitation
