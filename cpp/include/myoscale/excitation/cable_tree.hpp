// Neural trees: the tree type, resampling at dx, FitzHugh-Nagumo on the tree
// by FTCS with the junction current balance, arrival times, NMJ events at the
// endings (SPEC.md §1.4, §2.1), and Monte-Carlo tree growth (§2.2).
//
// Tree (§2.2 step 6): nodes (positions), segments (parent -> child), one root;
// every other node has exactly one parent. Each segment carries a radius r;
// its relative cross-section ("per-branch area" A_b of §1.4) is r^2 (radius 1
// gives the SPEC default A_b = 1). Endings are the leaves (degree 1, not the
// root); each ending serves a set of muscle (target) point indices.
//
// Branches: maximal chains between "special" nodes (root, junctions = nodes of
// degree >= 3, endings, and nodes where the radius changes). Resampling (§1.4):
// a branch of path length L gets n = max(1, round(L/dx)) equal intervals of
// h = L/n along its polyline; special nodes are shared by the branches they
// join. With L a multiple of dx, h = dx exactly (the SPEC case).
//
// FHN on the tree (§1.4, set S1 by default; any FhnParameters):
//   interior nodes:  V' = V + dt (c1 (V_{m-1} - 2V_m + V_{m+1})/h^2 + f(V, W))   (FTCS, the cable kernel)
//   free ends (endings, a root with one branch): Neumann ghost, c1 2(V_1 - V_0)/h^2
//   junctions (and a root with >= 2 branches) [R] eq 8.3:
//     V_O' = V_O + dt [c1 sum_b A_b (V^b_nb - V_O)/(A h_b) + f(V_O, W_O)]
//   (A = junction_area x A_in, A_in the area of the branch into O (the root: its
//   largest branch), default junction_area 0.1 = dx; with h_b = dx and A_b = 1 this is
//   the SPEC's (V^p_last + sum_c V^c_1 - (1 + N_c) V_O)/(A dx)); W by forward Euler.
//   Scaling the junction capacitance with A_in (an extension: the SPEC has unit
//   areas, where it changes nothing) makes a junction whose children's areas sum
//   to the parent's (myoscale.excitation.cable_tree.area_matched) a plain cable
//   point: without it a dense grown tree blocks conduction at its junctions.
//   Root stimulus: Is added to the root's nodal equation for the steps
//   n < round(Ts/dt), evaluated at t_n (§1.3 "end node" form; TREE-1).
//   Stimulus train (§11 step 1, extension of §1.4's single pulse): with
//   stimulus_onsets t_1 < t_2 < ... (0 <= t_k < t_end) the root is on for the
//   steps k_e <= n < k_e + round(Ts/dt), k_e = round(t_k/dt), for any pulse
//   (overlapping pulses are not added twice); empty = one pulse at t = 0.
// Stability (checked before the run, StabilityError naming the bound unless
// allow_unstable): every branch's cable bound dt <= 2/(4 c1/h_b^2 + max|f'|)
// (§1.3 eq 4.44) and every junction's bound
//   dt (c1 sum_b A_b/(A h_b) + max|f'|) <= 2 (A = junction_area x A_in),
// the SPEC's (1 + N_c) dt c1/(A dx) + 3 dt <= 2 for h_b = dx, A_b = 1, S1.
// Arrival at a node: the package crossing detector (core/crossings), downward
// through `arrival_level` (default 0), t_{n+1} of the crossing step (§0).
// NMJ (§2.1): at each ending, events at downward crossings of V_th with the
// re-arm rule (V back above V_re, and t_ref since the last event).
//
// Monte-Carlo growth (§2.2) is implemented exactly as SPEC.md states it, with
// numpy's PCG64 (XSL-RR 128/64) stream reproduced bit for bit: the Python
// layer seeds numpy.random.default_rng(seed) and passes its bit-generator
// state; rng.choice(n, 2, replace=False) (Floyd + one shuffle swap, Lemire's
// bounded 32-bit draws with numpy's buffered upper half) and rng.uniform
// (53-bit doubles) are reproduced here. Choices the SPEC leaves open
// (documented extensions): a centroid that coincides with its tip grows along
// the parent direction with length l; after the retries the "straight,
// unperturbed segment" is tip + min(l, |g - tip|) u, not clipped; targets must
// be distinct (coincident targets are refused) and, if a domain box is given,
// inside it. The distance test uses a uniform hash grid of cell l (segments
// are at most l long), so growth is O(n log n) in the targets.
//
// Memory: a tree of N nodes holds ~6 doubles per node (position, radius, path
// length) plus the served index lists (8 bytes per target); a resampled grid
// of M solver nodes holds ~5 doubles per node; a run holds 6 doubles per node
// (V, W in two buffers plus ghosts), the arrival times (1 double per node) and
// the probe histories (8 bytes per probe per recorded step).
#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "myoscale/core/progress.hpp"
#include "myoscale/core/types.hpp"
#include "myoscale/excitation/fitzhugh_nagumo.hpp"

namespace myoscale::excitation {

// ------------------------------------------------------------------ tree type

struct NeuralTree {
    RowMatrixXd points;                       ///< (N x 3) node positions
    std::vector<Index> parent;                ///< parent[root] = -1
    std::vector<double> radius;               ///< radius of segment (parent[i], i); radius[root] = 1
    Index root = 0;
    std::vector<Index> endings;               ///< leaves other than the root, ascending
    std::vector<std::int64_t> served_indptr;  ///< CSR over endings (endings.size() + 1 entries)
    std::vector<std::int64_t> served;         ///< target point indices served by each ending
    std::vector<double> path_length;          ///< distance along the tree from the root, per node

    Index size() const { return points.rows(); }
};

/// Build and validate a tree from undirected segments (E x 2 node indices),
/// oriented away from `root`. radius: one per segment (empty: all 1).
/// served_indptr/served: CSR over the endings in ascending node order (empty:
/// nothing served). InputError naming the node for: a cycle, a part not
/// connected to the root, a zero-length segment, a non-positive or non-finite
/// radius (area), non-finite positions, bad indices.
NeuralTree make_tree(const RowMatrixXd& points, const std::vector<std::array<Index, 2>>& segments, Index root,
                     const std::vector<double>& radius, const std::vector<std::int64_t>& served_indptr,
                     const std::vector<std::int64_t>& served);

/// Bytes a tree of n_nodes nodes serving n_served points occupies.
double tree_memory_bytes(Index n_nodes, Index n_served);

// --------------------------------------------------------------- resampling

struct TreeGridBranch {
    Index start = -1, end = -1;  ///< special grid nodes (start nearer the root)
    Index n_intervals = 1;       ///< n = max(1, round(L/dx))
    double length = 0.0;         ///< path length L
    double h = 0.0;              ///< L/n
    double area = 1.0;           ///< A_b = radius^2
    Index first_interior = -1;   ///< grid index of interior node 1 (n - 1 consecutive nodes), -1 if none
};

/// The solver grid of a tree resampled at dx (§1.4). Grid nodes: the special
/// nodes first (in tree-node order), then each branch's interior nodes in
/// order from start to end.
struct TreeGrid {
    double dx = 0.1;
    Index n_special = 0;
    RowMatrixXd positions;                 ///< (M x 3)
    std::vector<Index> tree_node;          ///< tree node of each grid node (-1 for interior nodes)
    std::vector<Index> branch_of;          ///< branch of each interior grid node (-1 for special nodes)
    std::vector<TreeGridBranch> branches;
    Index root = 0;                        ///< grid index of the root
    std::vector<Index> endings;            ///< grid index of each tree ending (same order)
    std::vector<std::int64_t> edges;       ///< (n_edges x 2) row-major grid edges

    Index size() const { return positions.rows(); }
};

/// Resample the tree at dx (> 0). MemoryBudgetError before allocating a grid
/// larger than the budget.
TreeGrid resample_tree(const NeuralTree& tree, double dx);

// ------------------------------------------------------------------ FHN run

struct TreeOptions {
    double dt = 0.004;                  ///< §1.4
    double t_end = 20.0;                ///< N = step_count(t_end, dt)
    double junction_area = 0.1;         ///< A of eq 8.3 (the "nodal area", SPEC default 0.1 = dx)
    double stimulus_current = -100.0;   ///< Is at the root (negative excites), |Is| <= kMaxFhnStimulus
    double stimulus_duration = 0.5;     ///< Ts: on for the steps n < step_count(Ts, dt)
    std::vector<double> stimulus_onsets;///< root stimulus train onsets (strictly increasing, in [0, t_end)); empty: {0}
    double v_initial = 1.2;             ///< §1.4: V = 1.2, W = -0.625 everywhere (rounded rest state)
    double w_initial = -0.625;
    double arrival_level = 0.0;         ///< arrival = first downward crossing of this level
    bool interpolate = false;           ///< arrival by linear interpolation instead of t_{n+1}
    double nmj_threshold = 0.0;         ///< V_th (§2.1)
    double nmj_rearm = 0.5;             ///< V_re (§2.1), > V_th
    double nmj_refractory = 0.0;        ///< t_ref (§2.1), >= 0
    std::vector<Index> probe_nodes;     ///< grid nodes whose V is recorded
    Index record_every = 1;             ///< record the probes every k steps (row 0 = t_0)
    bool allow_unstable = false;        ///< above a stability bound: run, stop at divergence
    double bound_v_lo = -2.0;           ///< V range of max|f'| in the bounds (§1.3 (a))
    double bound_v_hi = 1.2;
};

/// The tightest FTCS stability bound of a grid (§1.3 eq 4.44 per branch, §1.4
/// per junction) and where it is.
struct TreeBound {
    double dt = 0.0;           ///< the tightest bound
    bool junction = false;     ///< true: a junction bound, false: a branch (cable) bound
    Index where = -1;          ///< grid node (junction) or branch index
    double cable_dt = 0.0;     ///< tightest cable bound over the branches
    double junction_dt = 0.0;  ///< tightest junction bound (+inf without junctions)
    Index junction_node = -1;  ///< grid node of the tightest junction
    Index cable_branch = -1;   ///< branch of the tightest cable bound
};
TreeBound tree_stability_bound(const FhnParameters& p, const TreeGrid& g, double junction_area, double v_lo,
                               double v_hi);

struct TreeResult {
    Index n_steps = 0;
    Index stimulus_steps = 0;             ///< steps per pulse, round(Ts/dt)
    Index n_stimuli = 1;                  ///< pulses of the root stimulus train
    Index steps_done = 0;
    Index diverged_at_step = -1;          ///< allow_unstable: first non-finite step, else -1
    bool interrupted = false;
    VectorXd arrival;                     ///< per grid node; NaN where the level was never crossed
    std::vector<Index> nmj_ending;        ///< NMJ events: index into grid.endings ...
    std::vector<double> nmj_time;         ///< ... and time, in time order
    std::vector<double> probe_t;          ///< recorded times
    RowMatrixXd probe_v;                  ///< (records x probes)
    VectorXd v_final, w_final;            ///< per grid node, last complete state
};

void validate(const FhnParameters& p, const TreeOptions& o, const TreeGrid& g);
double tree_run_memory_bytes(const TreeOptions& o, const TreeGrid& g);

/// Run FHN on the grid (§1.4). NumericalError naming the step and node on a
/// non-finite state (unless allow_unstable). progress every 256 steps; an
/// interrupt request returns the last complete state with interrupted = true.
TreeResult solve_tree_fhn(const FhnParameters& p, const TreeGrid& g, const TreeOptions& o,
                          const ProgressFn& progress = nullptr);

/// Benchmark kernel: n_steps unstimulated FTCS tree steps in place on v, w
/// (grid order); returns the steps done (stops on an interrupt request).
Index tree_fhn_advance(const FhnParameters& p, const TreeGrid& g, double dt, double junction_area, double* v,
                       double* w, Index n_steps);

// --------------------------------------------------------------- RNG (numpy)

/// numpy's PCG64 bit generator (XSL-RR 128/64) with its 32-bit buffer, and
/// the Generator conversions §2.2 uses, bit for bit.
class Pcg64 {
public:
    Pcg64(std::uint64_t state_hi, std::uint64_t state_lo, std::uint64_t inc_hi, std::uint64_t inc_lo,
          bool has_uint32, std::uint32_t uinteger);
    std::uint64_t next64();
    std::uint32_t next32();
    double next_double();                          ///< (next64 >> 11) * 2^-53
    double uniform(double low, double high);       ///< low + (high - low) next_double
    std::uint64_t bounded(std::uint64_t range);    ///< uniform on [0, range] (numpy random_bounded_uint64, range < 2^32 - 1 uses Lemire 32-bit)
    std::array<std::int64_t, 2> choice2(std::int64_t n);  ///< rng.choice(n, 2, replace=False)
    std::array<std::uint64_t, 4> state() const;    ///< state_hi, state_lo, inc_hi, inc_lo
    bool has_uint32() const { return has_uint32_; }
    std::uint32_t uinteger() const { return uinteger_; }

private:
    unsigned __int128 state_, inc_;
    bool has_uint32_;
    std::uint32_t uinteger_;
};

// ------------------------------------------------------------------- growth

struct GrowthOptions {
    std::array<double, 3> root{0.0, 0.0, 0.0};       ///< r0
    std::array<double, 3> direction{1.0, 0.0, 0.0};  ///< initial direction (parent direction of the root's children)
    double segment_length = 1.0;                     ///< l (SPEC default 10 dx)
    double theta_max = 60.0;                         ///< branching-angle limit, degrees, in (0, 180]
    Index n_end = 1;                                 ///< max points per ending
    int max_retries = 10;                            ///< distance-test retries before the straight segment
    int max_lloyd = 100;                             ///< 2-means iteration cap
    bool has_domain = false;                         ///< refuse targets outside [domain_lo, domain_hi]
    std::array<double, 3> domain_lo{0.0, 0.0, 0.0};
    std::array<double, 3> domain_hi{0.0, 0.0, 0.0};
};

void validate(const GrowthOptions& o);

struct GrowthStats {
    Index rejected = 0;      ///< candidates rejected by the distance test
    Index straight = 0;      ///< segments taken straight after the retries
    Index median_splits = 0; ///< territories split by the empty-cluster rule
    Index lloyd_iterations = 0;
    bool interrupted = false;
};

/// Grow a tree serving the targets (n x 3, distinct, n > n_end) by §2.2 with
/// the given generator (advanced in place). Throws Interrupted on Ctrl-C.
NeuralTree grow_tree(const RowMatrixXd& targets, const GrowthOptions& o, Pcg64& rng, GrowthStats* stats = nullptr);

/// Minimum distance between the segments [a, b] and [c, d].
double segment_distance(const double* a, const double* b, const double* c, const double* d);

}  // namespace myoscale::excitation
