// Clipped Voronoi integration cells; see voronoi.hpp (SPEC.md §7.3).
#include "myoscale/meshfree/voronoi.hpp"

#include "myoscale/core/interrupt.hpp"

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <exception>
#include <string>

#ifdef _OPENMP
#include <omp.h>
#endif

#include "myoscale/core/errors.hpp"
#include "myoscale/core/validate.hpp"
#include "myoscale/meshfree/csr.hpp"

namespace myoscale::meshfree {

namespace {

using V2 = Eigen::Vector2d;
using V3 = Eigen::Vector3d;

// Tags: >= 0 a neighbour node (bisector face), < 0 a domain plane -1 - p.
inline std::int64_t plane_tag(Index p) { return -1 - static_cast<std::int64_t>(p); }

// ---------------------------------------------------------------- 2D polygons
struct Poly2 {
    std::vector<V2> v;               // counter-clockwise or clockwise, cyclic
    std::vector<std::int64_t> tag;   // tag[k]: edge v[k] -> v[k+1]
    bool empty() const { return v.size() < 3; }
};

// Keep {x : n.x <= c}; the new edge gets `tag`. eps: distance tolerance.
void clip(Poly2& P, const V2& n, double c, std::int64_t tag, double eps) {
    const std::size_t m = P.v.size();
    std::vector<double> d(m);
    double dmax = -INFINITY, dmin = INFINITY;
    for (std::size_t k = 0; k < m; ++k) {
        d[k] = n.dot(P.v[k]) - c;
        dmax = std::max(dmax, d[k]);
        dmin = std::min(dmin, d[k]);
    }
    if (dmax <= eps) return;  // untouched
    if (dmin >= -eps) { P.v.clear(); P.tag.clear(); return; }  // nothing (or a sliver) left
    Poly2 out;
    for (std::size_t k = 0; k < m; ++k) {
        const std::size_t l = (k + 1) % m;
        const bool pin = d[k] <= eps, qin = d[l] <= eps;
        if (pin) {
            out.v.push_back(P.v[k]);
            out.tag.push_back(P.tag[k]);  // edge k (or its part up to the cut) keeps its tag
        }
        if (pin != qin) {
            const double t = std::clamp(d[k] / (d[k] - d[l]), 0.0, 1.0);
            out.v.push_back(P.v[k] + t * (P.v[l] - P.v[k]));
            out.tag.push_back(pin ? tag : P.tag[k]);  // leaving: runs along the cut; entering: rest of edge k
        }
    }
    // Drop zero-length edges (a vertex on the cut line gives a duplicate).
    Poly2 clean;
    const std::size_t q = out.v.size();
    for (std::size_t k = 0; k < q; ++k) {
        const std::size_t l = (k + 1) % q;
        if ((out.v[l] - out.v[k]).norm() <= eps) continue;  // v[k] -> v[l] degenerate: keep v[l] only
        clean.v.push_back(out.v[k]);
        clean.tag.push_back(out.tag[k]);
    }
    P = std::move(clean);
    if (P.v.size() < 3) { P.v.clear(); P.tag.clear(); }
}

// ---------------------------------------------------------------- 3D polyhedra
// Every vertex carries the (sorted) tags of the dim faces that meet at it, so
// that it can be recomputed from its generators alone (canonical_vertex):
// the same vertex seen from every cell that shares it is then bit-identical,
// and the cells close exactly against each other.
using Key = std::array<std::int64_t, 3>;
constexpr std::int64_t kInvalid = INT64_MIN;
constexpr std::int64_t kBoxTag = INT64_MAX - 8;  // tags above: the initial far box

struct Face3 {
    std::vector<V3> v;
    std::int64_t tag;
    std::vector<Key> key;
};

// Key of the vertex where the edge between P and Q meets the cutting plane T.
Key edge_key(const Key& p, const Key& q, std::int64_t T) {
    std::int64_t common[3];
    int m = 0;
    for (auto a : p)
        for (auto b : q)
            if (a == b && a != kInvalid && m < 3) common[m++] = a;
    if (m != 2) return {kInvalid, kInvalid, kInvalid};
    Key k{common[0], common[1], T};
    std::sort(k.begin(), k.end());
    return k;
}
using Poly3 = std::vector<Face3>;

void clip(Poly3& P, const V3& n, double c, std::int64_t tag, double eps) {
    double dmax = -INFINITY, dmin = INFINITY;
    for (const auto& f : P)
        for (const auto& x : f.v) {
            const double d = n.dot(x) - c;
            dmax = std::max(dmax, d);
            dmin = std::min(dmin, d);
        }
    if (dmax <= eps) return;
    if (dmin >= -eps) { P.clear(); return; }
    Poly3 out;
    out.reserve(P.size() + 1);
    std::vector<V3> cap;
    std::vector<Key> capkey;
    for (const auto& f : P) {
        Face3 g{{}, f.tag, {}};
        const std::size_t m = f.v.size();
        for (std::size_t k = 0; k < m; ++k) {
            const std::size_t l = (k + 1) % m;
            const double dp = n.dot(f.v[k]) - c, dq = n.dot(f.v[l]) - c;
            const bool pin = dp <= eps, qin = dq <= eps;
            if (pin) {
                g.v.push_back(f.v[k]);
                g.key.push_back(f.key[k]);
                if (dp >= -eps) { cap.push_back(f.v[k]); capkey.push_back(f.key[k]); }  // on the cutting plane
            }
            if (pin != qin) {
                const double t = std::clamp(dp / (dp - dq), 0.0, 1.0);
                const V3 x = f.v[k] + t * (f.v[l] - f.v[k]);
                const Key kk = edge_key(f.key[k], f.key[l], tag);
                g.v.push_back(x);
                g.key.push_back(kk);
                cap.push_back(x);
                capkey.push_back(kk);
            }
        }
        // Remove consecutive duplicates.
        Face3 h{{}, g.tag, {}};
        for (std::size_t k = 0; k < g.v.size(); ++k)
            if ((g.v[(k + 1) % g.v.size()] - g.v[k]).norm() > eps) { h.v.push_back(g.v[k]); h.key.push_back(g.key[k]); }
        if (h.v.size() >= 3) out.push_back(std::move(h));
    }
    // The cap: distinct points on the plane, ordered by angle (the cell is convex).
    std::vector<V3> pts;
    std::vector<Key> keys;
    for (std::size_t a = 0; a < cap.size(); ++a) {
        bool dup = false;
        for (const auto& y : pts)
            if ((cap[a] - y).norm() <= 10.0 * eps) { dup = true; break; }
        if (!dup) { pts.push_back(cap[a]); keys.push_back(capkey[a]); }
    }
    if (pts.size() >= 3) {
        V3 ctr = V3::Zero();
        for (const auto& x : pts) ctr += x;
        ctr /= static_cast<double>(pts.size());
        const V3 nn = n.normalized();
        V3 u = (std::abs(nn.x()) < 0.9 ? V3::UnitX() : V3::UnitY()).cross(nn).normalized();
        const V3 w = nn.cross(u);
        std::vector<std::pair<double, std::size_t>> ang(pts.size());
        for (std::size_t k = 0; k < pts.size(); ++k)
            ang[k] = {std::atan2((pts[k] - ctr).dot(w), (pts[k] - ctr).dot(u)), k};
        std::sort(ang.begin(), ang.end());
        Face3 capf{{}, tag, {}};
        for (const auto& a : ang) { capf.v.push_back(pts[a.second]); capf.key.push_back(keys[a.second]); }
        out.push_back(std::move(capf));
    }
    P = std::move(out);
    if (P.size() < 4) P.clear();
}

// ---------------------------------------------------------------- quadrature
struct Emitter {
    int dim;
    std::vector<double> gx, gw;  // Gauss-Legendre on [-1, 1]
    CellFaces* out;
    void emit(const double* x, const double* n, double w, Index owner, Index nb) {
        out->points.insert(out->points.end(), x, x + dim);
        out->normals.insert(out->normals.end(), n, n + dim);
        out->weights.push_back(w);
        out->owner.push_back(owner);
        out->neighbour.push_back(nb);
    }
    // 2D edge a -> b, unit outward normal n.
    void edge(const V2& a, const V2& b, const V2& n, Index owner, Index nb) {
        const double len = (b - a).norm();
        for (std::size_t g = 0; g < gx.size(); ++g) {
            const V2 x = 0.5 * (a + b) + 0.5 * gx[g] * (b - a);
            emit(x.data(), n.data(), 0.5 * len * gw[g], owner, nb);
        }
    }
    // 3D convex polygon, unit outward normal n: fan from the vertex centroid,
    // collapsed n_g x n_g Gauss rule on each triangle.
    void polygon(const std::vector<V3>& v, const V3& n, Index owner, Index nb) {
        V3 c = V3::Zero();
        for (const auto& x : v) c += x;
        c /= static_cast<double>(v.size());
        for (std::size_t k = 0; k < v.size(); ++k) {
            const V3& b = v[k];
            const V3& e = v[(k + 1) % v.size()];
            const double area2 = (b - c).cross(e - c).norm();  // twice the triangle area
            if (area2 <= 0.0) continue;
            for (std::size_t i = 0; i < gx.size(); ++i)
                for (std::size_t j = 0; j < gx.size(); ++j) {
                    const double s = 0.5 * (1.0 + gx[i]), t = 0.5 * (1.0 + gx[j]);
                    const double u = s * (1.0 - t), w = t;
                    const V3 x = c + u * (b - c) + w * (e - c);
                    emit(x.data(), n.data(), area2 * (1.0 - t) * 0.25 * gw[i] * gw[j], owner, nb);
                }
        }
    }
};

// The box with corners c (ordered as in build_domain), faces tagged kBoxTag + f.
Poly3 far_box(const V3 (&c)[8]) {
    static const int f[6][4] = {{0, 3, 2, 1}, {4, 5, 6, 7}, {0, 1, 5, 4}, {2, 3, 7, 6}, {1, 2, 6, 5}, {0, 4, 7, 3}};
    std::vector<std::vector<std::int64_t>> corner(8);
    for (int q = 0; q < 6; ++q)
        for (int j = 0; j < 4; ++j) corner[f[q][j]].push_back(kBoxTag + q);
    Poly3 p;
    for (int q = 0; q < 6; ++q) {
        Face3 face{{}, kBoxTag + q, {}};
        for (int j = 0; j < 4; ++j) {
            face.v.push_back(c[f[q][j]]);
            const auto& t = corner[f[q][j]];
            face.key.push_back({t[0], t[1], t[2]});
        }
        p.push_back(std::move(face));
    }
    return p;
}

struct Domain {
    int dim;
    std::vector<double> n;       // P x dim, unit
    std::vector<double> c;       // P
    std::vector<std::int64_t> ptr;
    std::vector<char> interface; // per plane: interior to the domain (shared by two pieces)
    std::vector<Index> rep;      // per plane: lowest-numbered plane with the same points (either normal sign)
    std::vector<Poly2> piece2;
    std::vector<Poly3> piece3;
    std::vector<std::array<double, 6>> box;  // piece bounding boxes lo[3], hi[3]
    double eps = 0.0;
    double extent = 1.0;
    Index n_pieces() const { return static_cast<Index>(ptr.size()) - 1; }

    bool inside_piece(Index k, const double* x, double tol) const {
        for (auto p = ptr[k]; p < ptr[k + 1]; ++p) {
            double d = -c[p];
            for (int i = 0; i < dim; ++i) d += n[p * dim + i] * x[i];
            if (d > tol) return false;
        }
        return true;
    }
    bool inside_other(Index k, const double* x, double tol) const {
        for (Index j = 0; j < n_pieces(); ++j)
            if (j != k && inside_piece(j, x, tol)) return true;
        return false;
    }
};

void bounds2(const Poly2& p, std::array<double, 6>& b) {
    b = {INFINITY, INFINITY, 0, -INFINITY, -INFINITY, 0};
    for (const auto& x : p.v)
        for (int i = 0; i < 2; ++i) { b[i] = std::min(b[i], x[i]); b[3 + i] = std::max(b[3 + i], x[i]); }
}
void bounds3(const Poly3& p, std::array<double, 6>& b) {
    b = {INFINITY, INFINITY, INFINITY, -INFINITY, -INFINITY, -INFINITY};
    for (const auto& f : p)
        for (const auto& x : f.v)
            for (int i = 0; i < 3; ++i) { b[i] = std::min(b[i], x[i]); b[3 + i] = std::max(b[3 + i], x[i]); }
}
bool overlap(const std::array<double, 6>& a, const std::array<double, 6>& b, int dim, double tol) {
    for (int i = 0; i < dim; ++i)
        if (a[i] > b[3 + i] + tol || b[i] > a[3 + i] + tol) return false;
    return true;
}

Domain build_domain(const VoronoiInput& in, double extent) {
    Domain D;
    D.dim = in.dim;
    D.ptr = in.piece_indptr;
    const Index P = static_cast<Index>(in.plane_offsets.size());
    if (D.ptr.size() < 2 || D.ptr.front() != 0 || D.ptr.back() != P)
        throw InputError("domain: piece_indptr must start at 0 and end at the number of planes (" + std::to_string(P) + ")");
    D.n.resize(P * in.dim);
    D.c.resize(P);
    for (Index p = 0; p < P; ++p) {
        double len = 0.0;
        for (int i = 0; i < in.dim; ++i) len += in.plane_normals[p * in.dim + i] * in.plane_normals[p * in.dim + i];
        len = std::sqrt(len);
        if (!(len > 0.0) || !std::isfinite(in.plane_offsets[p]))
            throw InputError("domain: plane " + std::to_string(p) + " has a zero or non-finite normal or offset");
        for (int i = 0; i < in.dim; ++i) D.n[p * in.dim + i] = in.plane_normals[p * in.dim + i] / len;
        D.c[p] = in.plane_offsets[p] / len;
    }
    D.eps = 1e-14 * extent;
    D.extent = extent;
    // Coincident planes (an interface seen from its two pieces) share one
    // representative, so vertices on them are computed identically.
    D.rep.resize(P);
    for (Index p = 0; p < P; ++p) {
        D.rep[p] = p;
        for (Index q = 0; q < p; ++q) {
            double dn = 0.0, sg = 0.0;
            for (int i = 0; i < in.dim; ++i) sg += D.n[p * in.dim + i] * D.n[q * in.dim + i];
            sg = sg < 0.0 ? -1.0 : 1.0;
            for (int i = 0; i < in.dim; ++i) dn = std::max(dn, std::abs(D.n[p * in.dim + i] - sg * D.n[q * in.dim + i]));
            if (dn <= 1e-15 && std::abs(D.c[p] - sg * D.c[q]) <= 1e-15 * extent) { D.rep[p] = D.rep[q]; break; }
        }
    }  // clipping tolerance: far below any cell size, above round-off
    const double R = 4.0 * extent;  // a box far outside every node
    const Index K = D.n_pieces();
    D.box.resize(K);
    for (Index k = 0; k < K; ++k) {
        if (D.ptr[k + 1] <= D.ptr[k]) throw InputError("domain: piece " + std::to_string(k) + " has no planes");
        if (in.dim == 2) {
            Poly2 p;
            p.v = {V2(-R, -R), V2(R, -R), V2(R, R), V2(-R, R)};
            p.tag = {INT64_MAX, INT64_MAX, INT64_MAX, INT64_MAX};
            for (auto q = D.ptr[k]; q < D.ptr[k + 1]; ++q)
                clip(p, V2(D.n[q * 2], D.n[q * 2 + 1]), D.c[q], plane_tag(q), D.eps);
            for (auto t : p.tag)
                if (t == INT64_MAX) throw InputError("domain: piece " + std::to_string(k) + " is unbounded or does not enclose the nodes' region");
            if (p.empty()) throw InputError("domain: piece " + std::to_string(k) + " is empty");
            bounds2(p, D.box[k]);
            D.piece2.push_back(std::move(p));
        } else {
            Poly3 p;
            const V3 c[8] = {V3(-R, -R, -R), V3(R, -R, -R), V3(R, R, -R), V3(-R, R, -R),
                             V3(-R, -R, R),  V3(R, -R, R),  V3(R, R, R),  V3(-R, R, R)};
            p = far_box(c);
            for (auto q = D.ptr[k]; q < D.ptr[k + 1]; ++q)
                clip(p, V3(D.n[q * 3], D.n[q * 3 + 1], D.n[q * 3 + 2]), D.c[q], plane_tag(q), D.eps);
            if (p.empty()) throw InputError("domain: piece " + std::to_string(k) + " is empty");
            for (const auto& face : p)
                if (face.tag >= kBoxTag) throw InputError("domain: piece " + std::to_string(k) + " is unbounded or does not enclose the nodes' region");
            bounds3(p, D.box[k]);
            D.piece3.push_back(std::move(p));
        }
    }
    // Interface planes: a piece face whose outside neighbourhood lies in another
    // piece. Every point of the face must agree (conforming decomposition).
    D.interface.assign(P, 0);
    const double delta = 1e-7 * extent;
    for (Index k = 0; k < K; ++k) {
        std::vector<std::pair<std::int64_t, std::vector<Eigen::Vector3d>>> faces;
        if (in.dim == 2) {
            const Poly2& p = D.piece2[k];
            for (std::size_t e = 0; e < p.v.size(); ++e) {
                const V2 a = p.v[e], b = p.v[(e + 1) % p.v.size()];
                faces.push_back({p.tag[e], {V3(a.x(), a.y(), 0), V3(b.x(), b.y(), 0)}});
            }
        } else {
            for (const auto& f : D.piece3[k]) faces.push_back({f.tag, f.v});
        }
        for (const auto& [tag, vs] : faces) {
            const Index q = -1 - tag;
            V3 ctr = V3::Zero();
            for (const auto& x : vs) ctr += x;
            ctr /= static_cast<double>(vs.size());
            V3 nn = V3::Zero();
            for (int i = 0; i < in.dim; ++i) nn[i] = D.n[q * in.dim + i];
            auto probe = [&](const V3& x) { const V3 y = x + delta * nn; return D.inside_other(k, y.data(), 0.1 * delta); };
            const bool inner = probe(ctr);
            for (const auto& x : vs)
                if (probe(ctr + 0.9 * (x - ctr)) != inner)
                    throw InputError("domain: face on plane " + std::to_string(q) + " of piece " + std::to_string(k) +
                                     " is partly on the boundary and partly shared with another piece: split the "
                                     "pieces so that they meet face to face (a conforming decomposition)");
            if (inner) D.interface[q] = 1;
        }
    }
    return D;
}

// ---------------------------------------------------------------- cells
struct CellBuilder {
    const VoronoiInput& in;
    const Domain& D;
    Emitter em;
    std::vector<std::pair<double, Index>> nb;

    void sorted_neighbours(Index L) {
        nb.clear();
        const int d = in.dim;
        for (auto e = in.nbr_indptr[L]; e < in.nbr_indptr[L + 1]; ++e) {
            const Index J = in.nbr_indices[e];
            double r2 = 0.0;
            for (int i = 0; i < d; ++i) {
                const double t = in.nodes[J * d + i] - in.nodes[L * d + i];
                r2 += t * t;
            }
            nb.push_back({r2, J});
        }
        std::sort(nb.begin(), nb.end());  // nearest first: the cell shrinks fastest
    }

    /// The vertex of cell L whose other generators (neighbour nodes >= 0,
    /// planes < 0) are key[0..nk): the point equidistant from the generator
    /// nodes and on the generator planes, solved in a canonical (sorted)
    /// order so that every cell sharing the vertex gets the same bits. Falls
    /// back to the clipped position for degenerate keys (more than dim faces
    /// meeting) or if the canonical point is not within 1e-8 of it.
    template <int Dim>
    Eigen::Matrix<double, Dim, 1> canonical(Index L, const std::int64_t* key, int nk,
                                            const Eigen::Matrix<double, Dim, 1>& old) const {
        using Vec = Eigen::Matrix<double, Dim, 1>;
        std::int64_t nodes[4], planes[3];
        int nn = 0, np = 0;
        nodes[nn++] = L;
        for (int i = 0; i < nk; ++i) {
            const std::int64_t t = key[i];
            if (t == kInvalid || t >= kBoxTag) return old;
            if (t >= 0) nodes[nn++] = t; else planes[np++] = D.rep[-1 - t];
        }
        if (nn - 1 + np != Dim) return old;
        std::sort(nodes, nodes + nn);
        std::sort(planes, planes + np);
        const double* x0 = &in.nodes[nodes[0] * Dim];
        Eigen::Matrix<double, Dim, Dim> A;
        Vec rhs;
        int r = 0;
        for (int i = 1; i < nn; ++i, ++r) {
            double ee = 0.0;
            for (int j = 0; j < Dim; ++j) {
                A(r, j) = in.nodes[nodes[i] * Dim + j] - x0[j];
                ee += A(r, j) * A(r, j);
            }
            rhs[r] = 0.5 * ee;
        }
        for (int i = 0; i < np; ++i, ++r) {
            double nx = 0.0;
            for (int j = 0; j < Dim; ++j) {
                A(r, j) = D.n[planes[i] * Dim + j];
                nx += A(r, j) * x0[j];
            }
            rhs[r] = D.c[planes[i]] - nx;
        }
        Vec x = A.partialPivLu().solve(rhs);
        for (int j = 0; j < Dim; ++j) x[j] += x0[j];
        if (!x.allFinite() || (x - old).norm() > 1e-8 * D.extent) return old;
        return x;
    }

    void cell2(Index L) {
        const V2 xL(in.nodes[L * 2], in.nodes[L * 2 + 1]);
        sorted_neighbours(L);
        for (Index k = 0; k < D.n_pieces(); ++k) {
            Poly2 p = D.piece2[k];
            for (const auto& [r2, J] : nb) {
                const V2 xJ(in.nodes[J * 2], in.nodes[J * 2 + 1]);
                clip(p, xJ - xL, (xJ - xL).dot(0.5 * (xL + xJ)), J, D.eps);
                if (p.empty()) break;
            }
            if (p.empty()) continue;
            {
                const std::size_t m = p.v.size();
                std::vector<V2> canon(m);
                for (std::size_t e = 0; e < m; ++e) {
                    const std::int64_t key[2] = {p.tag[(e + m - 1) % m], p.tag[e]};
                    canon[e] = canonical<2>(L, key, 2, p.v[e]);
                }
                p.v = std::move(canon);
            }
            V2 inner = V2::Zero();
            for (const auto& x : p.v) inner += x;
            inner /= static_cast<double>(p.v.size());
            for (std::size_t e = 0; e < p.v.size(); ++e) {
                const std::int64_t t = p.tag[e];
                if (t >= 0 ? t < L : D.interface[-1 - t]) continue;  // emitted by the other cell / cancels
                const V2 a = p.v[e], b = p.v[(e + 1) % p.v.size()];
                if ((b - a).norm() <= D.eps) continue;
                V2 n(b.y() - a.y(), a.x() - b.x());
                n.normalize();
                if (n.dot(0.5 * (a + b) - inner) < 0.0) n = -n;
                em.edge(a, b, n, L, t >= 0 ? t : -1);
            }
        }
    }

    void cell3(Index L) {
        const V3 xL(in.nodes[L * 3], in.nodes[L * 3 + 1], in.nodes[L * 3 + 2]);
        sorted_neighbours(L);
        std::array<double, 6> cb{};
        bool have_cb = false;
        if (D.n_pieces() > 1) {  // bounding box of the cell in the domain's box: skips far pieces
            Poly3 all;
            std::array<double, 6> db = D.box[0];
            for (const auto& b : D.box)
                for (int i = 0; i < 3; ++i) { db[i] = std::min(db[i], b[i]); db[3 + i] = std::max(db[3 + i], b[3 + i]); }
            const V3 lo(db[0], db[1], db[2]), hi(db[3], db[4], db[5]);
            const V3 c[8] = {V3(lo.x(), lo.y(), lo.z()), V3(hi.x(), lo.y(), lo.z()), V3(hi.x(), hi.y(), lo.z()),
                             V3(lo.x(), hi.y(), lo.z()), V3(lo.x(), lo.y(), hi.z()), V3(hi.x(), lo.y(), hi.z()),
                             V3(hi.x(), hi.y(), hi.z()), V3(lo.x(), hi.y(), hi.z())};
            all = far_box(c);
            for (const auto& [r2, J] : nb) {
                const V3 xJ(in.nodes[J * 3], in.nodes[J * 3 + 1], in.nodes[J * 3 + 2]);
                clip(all, xJ - xL, (xJ - xL).dot(0.5 * (xL + xJ)), J, D.eps);
            }
            if (!all.empty()) { bounds3(all, cb); have_cb = true; }
        }
        for (Index k = 0; k < D.n_pieces(); ++k) {
            if (have_cb && !overlap(cb, D.box[k], 3, 10.0 * D.eps)) continue;
            Poly3 p = D.piece3[k];
            for (const auto& [r2, J] : nb) {
                const V3 xJ(in.nodes[J * 3], in.nodes[J * 3 + 1], in.nodes[J * 3 + 2]);
                clip(p, xJ - xL, (xJ - xL).dot(0.5 * (xL + xJ)), J, D.eps);
                if (p.empty()) break;
            }
            if (p.empty()) continue;
            for (auto& f : p)
                for (std::size_t j = 0; j < f.v.size(); ++j) f.v[j] = canonical<3>(L, f.key[j].data(), 3, f.v[j]);
            V3 inner = V3::Zero();
            double cnt = 0.0;
            for (const auto& f : p)
                for (const auto& x : f.v) { inner += x; cnt += 1.0; }
            inner /= cnt;
            for (const auto& f : p) {
                const std::int64_t t = f.tag;
                if (t >= 0 ? t < L : D.interface[-1 - t]) continue;
                V3 n = V3::Zero(), ctr = V3::Zero();  // Newell normal
                for (std::size_t k2 = 0; k2 < f.v.size(); ++k2) {
                    const V3& a = f.v[k2];
                    const V3& b = f.v[(k2 + 1) % f.v.size()];
                    n += a.cross(b);
                    ctr += a;
                }
                ctr /= static_cast<double>(f.v.size());
                if (n.norm() <= D.eps * D.eps) continue;  // zero-area face
                n.normalize();
                if (n.dot(ctr - inner) < 0.0) n = -n;
                em.polygon(f.v, n, L, t >= 0 ? t : -1);
            }
        }
    }
};

}  // namespace

void validate(const VoronoiOptions& o) {
    if (!(o.min_volume_fraction >= 0.0 && o.min_volume_fraction < 1.0))
        throw InputError("VoronoiOptions.min_volume_fraction must be finite and in [0, 1), got " +
                         format_number(o.min_volume_fraction));
    if (o.n_gauss < 1 || o.n_gauss > 5)
        throw InputError("VoronoiOptions.n_gauss must be 1..5, got " + std::to_string(o.n_gauss));
}

CellFaces voronoi_cell_faces(const VoronoiInput& in, const VoronoiOptions& o) {
    validate(o);
    const int dim = in.dim;
    if (dim != 2 && dim != 3) throw InputError("Voronoi cells: dim must be 2 or 3, got " + std::to_string(dim));
    const Index n = static_cast<Index>(in.nodes.size()) / dim;
    if (n < dim + 1) throw InputError("Voronoi cells: at least dim + 1 nodes are needed");
    if (static_cast<Index>(in.nbr_indptr.size()) != n + 1 || in.nbr_indptr.front() != 0 ||
        in.nbr_indptr.back() != static_cast<std::int64_t>(in.nbr_indices.size()))
        throw InputError("Voronoi cells: the neighbour lists must be a CSR adjacency with one row per node");
    for (auto J : in.nbr_indices)
        if (J < 0 || J >= n) throw InputError("Voronoi cells: neighbour index " + std::to_string(J) + " out of range");
    double lo[3] = {INFINITY, INFINITY, INFINITY}, hi[3] = {-INFINITY, -INFINITY, -INFINITY};
    for (Index I = 0; I < n; ++I)
        for (int i = 0; i < dim; ++i) {
            const double x = in.nodes[I * dim + i];
            if (!std::isfinite(x)) throw InputError("Voronoi cells: node " + std::to_string(I) + " has a non-finite coordinate");
            lo[i] = std::min(lo[i], x);
            hi[i] = std::max(hi[i], x);
        }
    double extent = 0.0;
    for (int i = 0; i < dim; ++i) extent = std::max({extent, hi[i] - lo[i], std::abs(lo[i]), std::abs(hi[i])});
    for (double c : in.plane_offsets) extent = std::max(extent, std::abs(c));
    const Domain D = build_domain(in, extent);
    std::vector<double> gx, gw;
    gauss_legendre(o.n_gauss, gx, gw);

    const int T = block_count(n, o.threads, 256);
    std::vector<CellFaces> part(T);
    parallel_blocks(n, T, [&](int t, Index begin, Index end) {
        part[t].dim = dim;
        CellBuilder b{in, D, Emitter{dim, gx, gw, &part[t]}, {}};
        for (Index L = begin; L < end; ++L) {
            if ((L - begin) % 16 == 0 && interrupt_requested()) return;
            if (dim == 2) b.cell2(L); else b.cell3(L);
        }
    });
    check_interrupt("Voronoi cell construction");
    CellFaces f;
    f.dim = dim;
    f.n_cells = n;
    for (auto& p : part) {
        f.points.insert(f.points.end(), p.points.begin(), p.points.end());
        f.normals.insert(f.normals.end(), p.normals.begin(), p.normals.end());
        f.weights.insert(f.weights.end(), p.weights.begin(), p.weights.end());
        f.owner.insert(f.owner.end(), p.owner.begin(), p.owner.end());
        f.neighbour.insert(f.neighbour.end(), p.neighbour.begin(), p.neighbour.end());
        CellFaces().points.swap(p.points);
    }
    // Volumes from the same quadrature, V = (1/dim) \oint x . n (exact for the
    // linear integrand), so that sum_I b~_I x_I = I holds to round-off per cell.
    f.volumes.assign(n, 0.0);
    const Index Q = static_cast<Index>(f.weights.size());
    // Positions relative to the cell's node avoid cancellation far from the origin.
    auto flux = [&](Index q, Index L) {
        double xn = 0.0;
        for (int i = 0; i < dim; ++i) xn += (f.points[q * dim + i] - in.nodes[L * dim + i]) * f.normals[q * dim + i];
        return xn * f.weights[q] / dim;
    };
    for (Index q = 0; q < Q; ++q) {
        f.volumes[f.owner[q]] += flux(q, f.owner[q]);
        if (f.neighbour[q] >= 0) f.volumes[f.neighbour[q]] -= flux(q, f.neighbour[q]);
    }
    double mean = 0.0;
    for (double v : f.volumes) mean += v;
    mean /= static_cast<double>(n);
    for (Index L = 0; L < n; ++L)
        if (!(f.volumes[L] > o.min_volume_fraction * mean)) {
            std::string xs;
            for (int i = 0; i < dim; ++i) xs += (i ? ", " : "") + format_number(in.nodes[L * dim + i]);
            throw InputError("Voronoi cell of node " + std::to_string(L) + " at (" + xs + ") is degenerate: volume " +
                             format_number(f.volumes[L]) + " vs mean " + format_number(mean) +
                             " (node outside or on a corner of the domain, or nearly coincident with another node); "
                             "move or remove the node");
        }
    return f;
}

}  // namespace myoscale::meshfree
