// Quasi-static sequences (issue 12; SPEC.md §11 step 6: a quasi-static solve at every
// output time of the coupled pipeline, with a per-node activation that changes in time).
//
// At output time t_k the activation field α_k (per node) comes from the caller; the
// problem is solved by Newton (newton.hpp) along the path λ_prev -> 1, α_{k-1} -> α_k
// in one step from the converged state of t_{k-1} (cut back by halving when Newton
// needs it, up to max_cutbacks times): loads and prescribed displacements stay at full
// value (λ = 1; the first output time may start from initial_load < 1 to apply them),
// and the activation is never ramped from zero. The discretization, the pattern and the
// linear solver's symbolic analysis are built once for the whole sequence.
//
// Checkpoint: after every output time the sequence can be resumed from (fingerprint of
// the problem, index of the next output time, the time of the last completed one, λ,
// the converged u, the last activation per node). Nothing else is carried from one
// output time to the next (each starts a fresh step with the full path; the linear
// solver holds only its symbolic analysis, which depends on the pattern alone), so a
// resumed sequence equals the uninterrupted one bit for bit (for linear solvers
// without sticky_fallback, whose backend choice would otherwise be history).
//
// Methods with a factor of the projected tangent (newton.hpp, issue 15) keep it across output
// times, refresh it when Newton's policy says it is stale, and refactor at output indices
// k % newton.sequence_refactor_every == 0 when that is > 0 (default 0: the policy alone). The checkpoint carries the state that factor was made
// at (u, λ, α per cell), its stale flag, the excess-iteration rule's rate and count, and whether the Krylov -> direct rule (newton.hpp) fired on
// it (factor_direct: the later output times take exact-tangent steps until the next forced
// refactorization): a resumed run re-makes the same factor there (not
// counted in refactorizations), so it equals the uninterrupted run bit for bit at any index.
//
// Predictor (issue 15; an extension): from the third output time on (two converged output states
// u_{k-2}, u_{k-1} at t_{k-2}, t_{k-1}), Newton starts from the linear extrapolation
//   u_pred = u_{k-1} + w (u_{k-1} - u_{k-2}),   w = (t_k - t_{k-1}) / (t_{k-1} - t_{k-2}),
// when its residual at the new activation is smaller than that of u_{k-1} (both residual-only
// assemblies, ~1/30 of a tangent assembly each); F_ref keeps the residual at u_{k-1} (the
// unbalanced active force of the step), so the convergence test is the one without a predictor.
// With the activation changing smoothly the predictor residual is ~20x smaller (5 % per output:
// one Newton iteration per output time instead of two). From the fourth output time on (three
// states; issue 19) the quadratic through u_{k-3}, u_{k-2}, u_{k-1} at t_k is a third candidate (one
// more residual-only assembly), taken when its residual is the smallest: on the pipeline's T5
// mechanics (201 output times, 10,353 nodes) 285 Newton iterations against 307 with the linear one
// alone (the activation's rise and decay are smooth on the 0.3 ms output grid). If Newton fails from
// the chosen start, the output time is solved again from u_{k-1}. The checkpoint carries u_{k-2},
// t_{k-2} (previous_u, previous_time) and u_{k-3}, t_{k-3} (previous2_u, previous2_time) so a resumed
// run extrapolates as the uninterrupted one. Newton takes the residual
// of its start point from these checks (LoadPath::start: no residual assembled twice; where it
// converges at the start point, e.g. an unchanged activation, no assembly at all; iterates
// unchanged). The checks poll for Ctrl-C: an interrupt there stops at output time k - 1 (flagged,
// the message names the predictor's residual checks).

//
// In-run checkpoints (SequenceOptions::checkpoint_every > 0 with on_checkpoint): after every output
// index k with (k + 1) % checkpoint_every == 0 (and k + 1 < T) the callback gets the result so far with
// its checkpoint; the run goes on with its factor (no refactorization at a checkpoint: a resumed run
// re-makes the factor at the checkpoint's factor state, above, so it still equals this run bit for bit).
// The indices are global (k counts from the first output time, not from the resume point), so a resumed
// run checkpoints where the uninterrupted one does. Before this (issue 19 round 6) the pipeline ran its
// checkpoint chunks as separate resumed calls: 10 extra factorizations per 201 outputs at 10^4 nodes.
//
// A Newton failure, a progress callback returning false, or Ctrl-C stops the sequence;
// the result then holds every completed output time and the checkpoint of the last.
#pragma once
#include <cstdint>
#include <functional>
#include <string>
#include <vector>
#include "myoscale/mechanics/newton.hpp"

namespace myoscale::mechanics {

struct SequenceCheckpoint {
    std::uint64_t fingerprint = 0;     ///< MechanicsProblem::fingerprint() of the problem it belongs to
    Index next = 0;                    ///< index of the next output time to solve
    double time = 0.0;                 ///< output time of the last completed step (when next > 0)
    double load = 1.0;                 ///< λ of the state
    VectorXd u;                        ///< converged state (3 n_nodes)
    std::vector<double> activation;    ///< α per node of the state (empty: zero)
    // methods with a K+ factor (see above): the state it was made at; factor_u empty: none
    VectorXd factor_u;
    double factor_load = 1.0;
    std::vector<double> factor_alpha;  ///< α per cell (empty: zero)
    bool factor_stale = false;
    bool factor_direct = false;        ///< the Krylov -> direct rule fired on that factor (newton.hpp)
    double factor_rate = 0.0;          ///< the excess-iteration rule's state of that factor (newton.hpp)
    double factor_excess = 0.0;
    // the predictor (see above): the output state before u and its time; previous_u empty: none
    VectorXd previous_u;
    double previous_time = 0.0;
    VectorXd previous2_u;              ///< the output state before previous_u (the quadratic predictor)
    double previous2_time = 0.0;
};

/// α per node (n_nodes) at output index k, time t; must be finite and in [0, 1].
using ActivationFn = std::function<std::vector<double>(Index k, double t)>;

struct SequenceResult;

struct SequenceOptions {
    std::vector<double> times;          ///< output times (ms), strictly increasing
    std::vector<std::uint8_t> store;    ///< per output time: keep its state (empty: none)
    double initial_load = 1.0;          ///< λ of the initial state (a fresh start)
    NewtonOptions newton;               ///< load_steps, store_states and progress are not used
    ProgressFn progress;                ///< (output times done, total) after each; false stops
    /// OpenBLAS threads during the sequence (restored after it; capped like every thread count): the
    /// CHOLMOD factor's triangular solves in every GMRES iteration are small BLAS calls whose pool
    /// threads spin (sched_yield) between them and compete with the assembly's OpenMP threads. 0
    /// (default): the library's own setting. Measured on the 3D-1 box (10,353 nodes, the pipeline's
    /// T5 activation, first 8 output times, 1 OpenMP thread, machine load ~13): BLAS 1 thread 34.0 s
    /// CPU / 203 s wall against 49.7 s / 427 s with OpenBLAS's default 2 (forces within 2.9e-13).
    int blas_threads = 0;
    Index checkpoint_every = 0;         ///< in-run checkpoints (see above); 0: none
    /// the result so far (its checkpoint: the resume point) at each in-run checkpoint; false stops
    std::function<bool(const SequenceResult&)> on_checkpoint;
};

struct SequenceResult {
    bool completed = false;             ///< every output time converged
    bool interrupted = false;
    bool input_error = false;           ///< stopped by a bad activation field (message says why)
    std::string message;
    Index first = 0;                    ///< index of the first output time this run solved
    std::vector<double> times;          ///< completed output times
    std::vector<double> reactions;      ///< completed x sets x 3 (N)
    std::vector<std::string> reaction_names;
    std::vector<Index> state_index;     ///< output indices of the stored states
    std::vector<VectorXd> states;
    std::vector<int> iterations;        ///< Newton iterations per output time
    std::vector<int> cutbacks;          ///< step halvings per output time
    std::vector<double> seconds;        ///< wall time per output time
    /// of those: assembly (residual, tangent, K+; with the predictor's residual checks), factorization
    /// (K+ and the direct solver's) and linear solves (GMRES with its preconditioner, triangular solves)
    std::vector<double> assembly_seconds, factorize_seconds, solve_seconds;
    std::vector<Index> refactorizations;   ///< K+ factorizations per output time (issue 15 methods)
    std::vector<Index> krylov_iterations;  ///< GMRES iterations per output time
    std::vector<Index> direct_fallbacks;   ///< exact-tangent steps of the Krylov -> direct rule per output time
    std::vector<NewtonRecord> history;  ///< every Newton iteration (step = output index + 1)
    std::string linear_backend;
    SequenceCheckpoint checkpoint;      ///< resume point: the last completed output time
};

/// Run (or resume, when resume != null) the sequence. The activation at output k comes from
/// activation(k, times[k]).
SequenceResult solve_sequence(const MechanicsProblem& problem, const ActivationFn& activation,
                              const SequenceOptions& options, const VectorXd& initial_u = VectorXd(),
                              const std::vector<double>& initial_activation = {},
                              const SequenceCheckpoint* resume = nullptr);

}  // namespace myoscale::mechanics
