// FitzHugh-Nagumo in 1D/2D/3D tissue by the reproducing-kernel Galerkin method,
// with a conductivity that follows the local fibre direction (SPEC.md §1.5,
// dissertation §8.2, §8.5, eqs 8.4-8.9; verification GAL-1 and 3D-1 of §12).
//
// Weak form (zero flux):  ∫ w dV/dt + c1 ∫ ∇w·D∇V = ∫ w [c2 V - c3 V^3/3 + c4 W + Is]
// Discretisation V^h = Σ_I Ψ_I d_I (RK shape functions, meshfree/shape_functions.hpp):
//   M ḋ + c1 K d = F,   M_IJ = ∫ Ψ_I Ψ_J,   K_IJ = ∫ ∇Ψ_I·D∇Ψ_J,
//   F_I = ∫ Ψ_I f(V^h, W) + Σ_zones Is_z(t) ∫_zone Ψ_I,   dW/dt = g(V^h, W) at the quadrature points.
// (K is stored without c1, so the FHN set can change between runs.)
// D = R D_loc R^T, D_loc = diag(d11, d22, d33), R = [e1 e2 e3]: e1 the fibre
// direction, e2 = normalise(e1 × a) with a the global axis least aligned with
// e1, e3 = e1 × e2 (§1.5). In 2D e2 = (-e1_y, e1_x); in 1D D = d11.
//
// Quadrature: Gauss-Legendre, `gauss` points per direction (default 3, §8.5
// "third order Gauss") on integration cells given as axis-aligned boxes that
// tile the domain: the cells between the nodes of a box grid (GAL-1, 3D-1), or
// the voxel boxes of an image mask. W lives at the quadrature points. A
// stimulus zone (box or ball) carries its own quadrature: zone_gauss points per
// direction on each cell clipped to the zone's bounding box (ball: points
// outside the ball get weight 0), so b_z,I = ∫_zone Ψ_I is integrated
// independently of the cell rule (§1.5: "1D: 8 Gauss points on the zone").
//
// Storage (memory of a model of N nodes, C cells, q = gauss^dim points per
// cell, n_loc nodes covering a cell (64 on a 3D grid with dilation 1.5), r
// entries per matrix row): Ψ at the quadrature points as blocks shared by the
// cells whose q x n_loc block (in their sorted node order) and Gauss weights
// agree within kPsiBlockTolerance (1e-12 absolute; equal up to the round-off of
// the node coordinates): on a box grid or a voxel mask the interior cells share
// one block and each boundary class one more (27 in 3D), so the blocks cost a
// few hundred KB in all; cells of an irregular node set keep their own. A block
// keeps only its nonzero entries (512 of 27 x 64 on a 3D grid: a Gauss point
// sees 2 or 3 nodes per direction), as rows per quadrature point. Per cell: its
// node list (4 B x n_loc), block index and the node-major positions of its
// results (4 B x n_loc, for the deterministic gather of F in the IMEX and consistent steps;
// the lumped step adds the results into F in place). K (and M if consistent) as CSR
// with 32-bit column indices (12 B, 20 B with M, per entry) without the
// couplings that are exactly zero (r = 125 on a 3D grid: nodes two spacings
// apart; the cell lists pair nodes three apart, whose supports only touch);
// W (8 B per quadrature point); Ψ at the nodes (CSR, for V^h(x_I)); the lumped step's tiles
// (4 B per cell, 8 B per node) and K's shared row patterns (4 B per node). About
// 3 KB per node on a 3D grid with the lumped mass (measured: 2.8 KB on the 3D-1
// box, 3.1 KB on a 47^3 grid; it was 18 KB with dense per-cell blocks), 1 KB
// more with the consistent mass (assembly peaks higher: the cell-list pattern,
// 343 per row, before the exact zeros are dropped).
// Sharing a block replaces a cell's Ψ values by the representative's, a change
// below 1e-12 (round-off of the coordinates is ~1e-15): arrival times move by
// less than 1e-9 ms (measured against the dense blocks: 2e-16 relative with the
// lumped mass, 4e-13 with the consistent mass).
//
// Time stepping (d^n, W^n -> d^{n+1}, W^{n+1}; t_n = n dt; §0 step counts):
//   forward Euler (eq 8.9):  M (d^{n+1} - d^n)/dt + c1 K d^n = F^n,
//     lumped mass (default, M_L = row sums = ∫Ψ_I; the step runs in tiles of kStepTileCells
//     cells: a tile's reaction pass, adding each cell's results into F in place (a fixed
//     order that does not depend on the threads), then the update of the nodes it completes,
//     while F and d are in cache; rows of K with a shared pattern whose values agree with the
//     pattern's first row within 1e-12 relative read that row's values, four consecutive
//     nodes at a time) or consistent (one CG solve per step);
//   IMEX [extension]: (M + dt c1 K) d^{n+1} = M d^n + dt F^n (diffusion implicit,
//     reaction explicit; CG, Jacobi preconditioner, warm start from the extrapolation
//     2 d^n - d^{n-1}), step limited by the reaction;
//   W^{n+1} = W^n + dt g(V^h_n, W^n) at every quadrature point (both schemes).
// Stability (§1.5): forward Euler needs dt <= dt_c = 2/(λ_max(M^-1 c1 K) + max|f'|),
// max|f'| = max|c2 - c3 V^2| over V in [-2, 1.2] (= 3 c2 for S1-S3); IMEX
// needs dt <= 2/max|f'|. λ_max at start-up by power iteration accelerated
// by Lanczos (lumped: on M_L^-1/2 K M_L^-1/2, consistent: generalized, CG solves).
// dt = 0 asks for dt = min(dt_max, 0.9 dt_c) (§1.5: min(0.003 ms, 0.9 dt_c));
// a given dt above dt_c is a StabilityError naming the bound.
//
// Stimulation: zones are switched on by events (time t_e, zone z), each for
// the steps k_e <= n < k_e + round(Ts/dt), k_e = round(t_e/dt), evaluated at
// t_n (§0); a zone on through two overlapping events counts once. Events must
// be in time order. Arrival per node: the first downward crossing of `level`
// by V^h(x_I) (core/crossings.hpp), at t_{n+1} or interpolated in time; the
// number of crossings per node is reported (re-excitation by trains).
#pragma once

#include <algorithm>
#include <array>
#include <cstdint>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include "myoscale/core/parameters.hpp"
#include "myoscale/core/progress.hpp"
#include "myoscale/core/types.hpp"
#include "myoscale/excitation/fitzhugh_nagumo.hpp"
#include "myoscale/meshfree/shape_functions.hpp"

namespace myoscale::excitation {

// ---------------------------------------------------------------- parameters

/// D_loc = diag(d11, d22, d33) in the fibre frame ([A] §1.5: ref [149] lost).
struct MonodomainParameters {
    double d11 = 1.0;  ///< along the fibre
    double d22 = 0.1;  ///< across (e2)
    double d33 = 0.1;  ///< across (e3)
};

const StructTable<MonodomainParameters>& monodomain_parameter_table();
void validate(const MonodomainParameters& p);

/// e2, e3 completing the unit vector e1 (3D) to an orthonormal triad (§1.5).
void fibre_triad(const double* e1, double* e2, double* e3);

/// D = R D_loc R^T (dim x dim, row-major into d) for the unit fibre e1.
void rotated_conductivity(const MonodomainParameters& p, int dim, const double* e1, double* d);

/// Gauss-Legendre points and weights on [-1, 1] (n >= 1).
void gauss_legendre(int n, std::vector<double>& x, std::vector<double>& w);

// ------------------------------------------------------------------ assembly

enum class MassKind { Lumped, Consistent };
enum class FibreLocation { Nodes, Quadrature };

struct MonodomainAssemblyOptions {
    int gauss = 3;                              ///< points per direction per cell (§8.5)
    MassKind mass = MassKind::Lumped;           ///< Consistent also stores M (same pattern as K)
    FibreLocation fibres_at = FibreLocation::Nodes;  ///< per node (interpolated, renormalised) or per quadrature point
    double unit_tolerance = 1e-6;               ///< | |e| - 1 | accepted for a fibre vector
    int threads = 0;
};
void validate(const MonodomainAssemblyOptions& o);

/// CSR with 32-bit column indices (the per-step matrices).
struct Csr32 {
    Index n_rows = 0, n_cols = 0;
    std::vector<std::int64_t> indptr;
    std::vector<std::int32_t> indices;
    std::vector<double> values;
    Index nnz() const { return static_cast<Index>(indices.size()); }
};

/// Cells per tile of the lumped step (see MonodomainSystem::tile_cells): the tile's per-cell
/// results (C/T x n_loc x 8 B, 0.5 MB on a 3D grid) and the nodes' runs stay in the L2/L3 cache
/// between the reaction pass and the update.
constexpr Index kStepTileCells = 1024;

/// Two cells share a Ψ block when their entries agree within this (absolute; and their Gauss
/// weights within it relatively); entries below kPsiBlockDrop are left out of the blocks.
constexpr double kPsiBlockTolerance = 1e-12;
constexpr double kPsiBlockDrop = 1e-14;

/// The explicit step's work buffers kept between monodomain_euler_steps calls (see there):
/// type-erased (StepWork lives in monodomain_run.cpp), for one system address and thread count.
struct MonodomainStepCache {
    std::mutex mutex;
    std::shared_ptr<void> work;
    const void* owner = nullptr;
    int threads = -1;
};

/// Everything the time loop reads: built once by assemble_monodomain.
struct MonodomainSystem {
    /// monodomain_euler_steps' buffers, built at its first call (shared by copies, which the
    /// owner address tells apart; a concurrent caller builds its own).
    mutable std::shared_ptr<MonodomainStepCache> step_cache = std::make_shared<MonodomainStepCache>();
    int dim = 0;
    Index n_nodes = 0, n_cells = 0, n_quadrature = 0;
    int points_per_cell = 0;
    bool consistent = false;
    // Ψ at the quadrature points: blocks shared by cells (see Storage above).
    std::vector<std::int64_t> cell_node_ptr;   ///< C + 1: cell c covers cell_nodes[ptr[c]..ptr[c+1])
    std::vector<std::int32_t> cell_nodes;      ///< sorted per cell
    std::vector<std::int32_t> cell_block;      ///< C: the block of each cell
    std::vector<std::int32_t> block_cells;     ///< C: the cells grouped by block (cell order within a block)
    std::vector<std::int64_t> block_entry_ptr; ///< U (q + 1): entries of block b, point k at [b (q+1) + k, + 1)
    std::vector<std::int32_t> block_local;     ///< local node index (into the cell's node list) of each entry
    std::vector<double> block_values;          ///< Ψ value of each entry
    std::vector<double> block_weights;         ///< U x q: Gauss weight x cell volume of the block's points
    std::vector<double> quad_weights;          ///< Q (Gauss weight x cell volume)
    std::vector<double> quad_points;           ///< Q x dim
    // the per-cell results G_c (one per cell_nodes entry) are written node-major, so that F_I is
    // the sum of a contiguous run (the deterministic gather of F, in cell order)
    std::vector<std::int64_t> node_slot_ptr;   ///< N + 1: node I's results at [ptr[I], ptr[I+1])
    std::vector<std::int32_t> slot_position;   ///< cell_nodes layout -> position of that result
    // the lumped step in tiles (cache-local, same arithmetic): tile t = the cells [t kStepTileCells,
    // (t+1) kStepTileCells) grouped by block, then the nodes whose last cell is in tile t (their
    // results are complete: gathered, K d and updated while the tile's results are still in cache)
    std::vector<std::int32_t> tile_cells;      ///< C: the cells of each tile grouped by block (cell order within)
    std::vector<std::int64_t> tile_cell_ptr;   ///< T + 1
    std::vector<std::int32_t> tile_nodes;      ///< N: the nodes completed by each tile (node order within)
    std::vector<std::int64_t> tile_node_ptr;   ///< T + 1
    std::vector<std::int32_t> node_first_tile; ///< N: the tile of each node's first cell
    // shared column patterns of K's rows (a box grid: one per class of distance to the boundary;
    // empty when the node set has too many distinct ones): the lumped step reads row I's columns
    // as I + the offsets of its pattern (the same columns, in the same order)
    std::vector<std::int32_t> stiffness_row_pattern;   ///< N: pattern of K's row I (columns - I)
    std::vector<std::int64_t> stiffness_pattern_ptr;   ///< P + 1
    std::vector<std::int32_t> stiffness_pattern_offsets;
    Csr32 stiffness;                           ///< K without c1 (symmetric)
    std::vector<double> mass_values;           ///< consistent M on the stiffness pattern (empty if lumped)
    VectorXd lumped_mass;                      ///< row sums of M = ∫ Ψ_I
    Csr32 psi_nodes;                           ///< Ψ_J(x_I): V^h at the nodes
    std::vector<double> nodes;                 ///< N x dim (copy, for zones)
    Index n_blocks() const { return static_cast<Index>(block_weights.size()) / std::max(1, points_per_cell); }
    double memory_bytes() const;
    /// Bytes one lumped forward-Euler step reads and writes (the bandwidth bound's count).
    double step_bytes() const;
};

/// Bytes assemble_monodomain needs, estimated before any allocation.
double monodomain_memory_bytes(const meshfree::ReproducingKernel& rk, Index n_cells,
                               const MonodomainAssemblyOptions& o);

/// Assemble over the cells [cell_lo_c, cell_hi_c] (n_cells x dim each,
/// row-major; lo < hi). fibres: n_nodes x dim (fibres_at = Nodes) or
/// n_cells*gauss^dim x dim (Quadrature, cell-major, Gauss points in C order);
/// unit vectors (InputError naming the row otherwise); ignored in 1D (pass
/// nullptr). MemoryBudgetError before allocating above the budget; Ctrl-C
/// throws Interrupted.
MonodomainSystem assemble_monodomain(const meshfree::ReproducingKernel& rk, const double* cell_lo,
                                     const double* cell_hi, Index n_cells, const double* fibres,
                                     Index n_fibre_rows, const MonodomainParameters& D,
                                     const MonodomainAssemblyOptions& o);

// --------------------------------------------------------------------- zones

enum class ZoneShape { Box, Ball };

/// A stimulation zone: a box [lo, hi] or a ball |x - center| <= radius.
struct StimulusZone {
    ZoneShape shape = ZoneShape::Box;
    std::vector<double> lo, hi;     ///< box corners (dim entries)
    std::vector<double> center;     ///< ball centre (dim entries)
    double radius = 0.0;
};

/// b_z,I = ∫_zone Ψ_I for every zone: (n_zones x N) CSR. zone_gauss points per
/// direction on every cell clipped to the zone's bounding box. InputError for a
/// zone that contains no node (naming the zone) or has the wrong dimension.
Csr32 zone_loads(const meshfree::ReproducingKernel& rk, const MonodomainSystem& s, const double* cell_lo,
                 const double* cell_hi, const std::vector<StimulusZone>& zones, int zone_gauss, int threads);

/// Nodes inside each zone (the stimulated nodes), for reports and plots.
std::vector<Index> zone_node_counts(const MonodomainSystem& s, const std::vector<StimulusZone>& zones);

// ---------------------------------------------------------------- time loop

enum class MonodomainScheme { ForwardEuler, Imex };

struct MonodomainOptions {
    MonodomainScheme scheme = MonodomainScheme::ForwardEuler;
    double dt = 0.0;                       ///< 0: min(dt_max, 0.9 dt_c)
    double dt_max = 0.003;                 ///< §1.5 cap (ms with S3)
    double t_end = 0.0;                    ///< N = step_count(t_end, dt)
    double stimulus_current = -20.0;       ///< Is in every zone (§1.5 [A] Is_muscle)
    double stimulus_duration = 1.0;        ///< Ts per event
    std::vector<double> event_times;       ///< non-decreasing; empty: every zone at t = 0
    std::vector<Index> event_zones;        ///< zone of each event
    double level = 0.0;                    ///< arrival = downward crossing of level
    bool interpolate = true;               ///< arrival interpolated in time (else t_{n+1})
    double bound_v_lo = -2.0, bound_v_hi = 1.2;  ///< V range of max|f'| in the bound
    int power_iterations = 2000;           ///< at most
    double power_tol = 1e-7;               ///< relative change of the Rayleigh quotient
    double cg_tol = 1e-10;                 ///< relative residual of the CG solves
    int cg_max_iterations = 2000;
    std::vector<double> snapshot_times;    ///< record V^h at the nodes at these times
    int threads = 0;
};

/// λ_max and the bound of a scheme.
struct StabilityInfo {
    double lambda_max = 0.0;     ///< of M^-1 c1 K
    int iterations = 0;
    double max_abs_fprime = 0.0;
    double dt_bound = 0.0;       ///< forward Euler: 2/(λ_max + max|f'|); IMEX: 2/max|f'|
    double dt = 0.0;             ///< the step a run takes
};

/// λ_max(M^-1 c1 K): power iteration accelerated by Lanczos (the same Krylov space; its top
/// Ritz value is >= the power iterate's Rayleigh quotient), deterministic start vector;
/// power_iterations bounds the steps, power_tol the relative change that stops them.
StabilityInfo monodomain_stability(const MonodomainSystem& s, const FhnParameters& p, const MonodomainOptions& o);

struct MonodomainResult {
    StabilityInfo stability;
    Index n_steps = 0, steps_done = 0;
    bool interrupted = false;
    long cg_iterations = 0;                 ///< total over the run (consistent / IMEX)
    std::vector<double> arrival;            ///< first crossing per node (NaN: none)
    std::vector<Index> crossings;           ///< crossings per node
    RowMatrixXd probe_v;                    ///< steps_done + 1 x n_probes: V^h at the probes, row n = t_n
    std::vector<Index> snapshot_steps;
    RowMatrixXd snapshots_v;                ///< V^h at the nodes
    VectorXd d_final, v_final, w_final;     ///< coefficients, V^h at the nodes, W at the quadrature points
};

/// Bytes a run allocates beyond the system (state, probes, snapshots, events).
double monodomain_run_memory_bytes(const MonodomainSystem& s, const MonodomainOptions& o, Index n_probes,
                                   double dt);

/// Run from the rest state (V_R, W_R) of p. loads: zone_loads(...); probes:
/// Ψ at probe points (n_probes x N CSR, may be empty). StabilityError if dt >
/// bound; NumericalError naming step and node if V^h turns non-finite;
/// SolverError if CG fails. Ctrl-C or progress returning false stops at a
/// complete step (interrupted = true / steps_done < n_steps).
MonodomainResult run_monodomain(const MonodomainSystem& s, const FhnParameters& p, const Csr32& loads,
                                const Csr32& probes, const MonodomainOptions& o,
                                const ProgressFn& progress = nullptr);

/// One forward-Euler lumped-mass step without stimulus, in place (the benchmark kernel: the
/// same code as run_monodomain's lumped step); `scratch` holds >= N + C n_loc doubles (resized).
void monodomain_euler_steps(const MonodomainSystem& s, const FhnParameters& p, double dt, Index n_steps,
                            VectorXd& d, VectorXd& w, std::vector<double>& scratch, int threads);

/// Convert a meshfree CSR (width 1 or the first component) to Csr32.
Csr32 to_csr32(const meshfree::CsrRows& c);

}  // namespace myoscale::excitation
