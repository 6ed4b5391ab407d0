// Newton-Raphson along a load path for the penalty-regularised total-Lagrangian
// problem (SPEC.md §8, eq 5.19), on a MechanicsProblem (problem.hpp: the sum of
// its terms is the one operator Newton sees):
//
//   K^ν Δu = −R^ν,  R = R(u; λ(s), α(s)),   s in [0, 1] the path parameter,
//   λ(s) = λ0 + s (λ1 − λ0)                  (loads, prescribed displacements)
//   α(s) = α0 + s (α1 − α0) per cell         (activation)
//
// A plain solve is the path λ 0 -> 1, α 0 -> the problem's activation, over
// load_steps steps (s = step / load_steps: the SPEC.md §8 load stepping, where
// the activation ramps with the load factor). A quasi-static sequence
// (sequence.hpp) takes, at every output time, the path λ 1 -> 1, α_prev -> α_new
// in one step from the previous state: loads stay at full value, the activation
// is never ramped from zero.
//
// Convergence (max-norms), by step kind:
// * full Newton (exact tangent, direct solve; SPEC.md §8): F_ref = max(|λ f_ext|,
//   |f_pen|); converged when |R| <= tol_R F_ref, or |Δu| <= tol_u max(|u|, s) and
//   |R| <= 100 tol_R F_ref; F_ref = 0 is converged at the predictor.
// * inexact or linearly converging steps (Krylov solves with a forcing term;
//   modified Newton with a reused factor, next issue): a small |Δu| does not mean
//   a small error when the iteration contracts only linearly (error ≈ ρ/(1−ρ) |Δu|,
//   ρ = |Δu_k| / |Δu_{k−1}|), so the increment test uses that estimate:
//   ρ < 1 and ρ/(1−ρ) |Δu| <= tol_u max(|u|, s) and |R| <= 100 tol_R F_ref; before
//   two increments exist only the residual test applies. The residual test
//   |R| <= tol_R F_ref is the same for every step kind.
// Extension: when the activation changes along the path (α1 given and α0 != α1),
// F_ref also includes the predictor residual |R^0| of the step (the unbalanced
// active force); otherwise a free contraction would be "converged" at the predictor
// (F_ref = 0) or never converge (F_ref ~ round-off). A step that does
// not converge in max_iterations, whose |R| grows over 3 iterations in a row,
// whose linear solve fails, or that inverts a cell (det F <= 0,
// InvertedConfigurationError) is cut in half, up to max_cutbacks times per
// load step; then the run stops and returns the last converged state with the
// full residual history (converged = false, message says why). Assemblies
// whose residual or tangent overflow (NumericalError) are backed off like
// inversions; a run that fails on one throws the NumericalError. Every Newton
// iteration polls for Ctrl-C: the run then returns the last converged state
// with interrupted = true.
//
// Line search (extension; issue 5): the Newton step u + η Δu takes the first
// η in {1, 1/2, 1/4, ...} (at most line_search_max halvings) that passes the
// test of the line_search mode:
// * "safeguard" (default): the trial assembles (no cell with det F <= 0) and
//   its residual is finite. Full Newton steps are kept whenever they are
//   admissible, so converging runs are unchanged; a step that would invert the
//   body is shortened instead of failing the attempt (and cutting the load).
// * "slope": in addition, the slope along Δu, g(η) = R(u + η Δu)·Δu, has not
//   overshot the stationary point by more than ψ = line_search_slope:
//   g(η)/g(0) >= -ψ (Crisfield's energy line search criterion |g| <= ψ|g(0)|,
//   without acting on undershoot; for a potential problem g is the derivative
//   of the energy along Δu; for follower loads R·Δu is the virtual work of the
//   residual on the step). Not the default: nearly incompressible bodies
//   (K >= 1e4 μ) overshoot in g at full steps that still converge
//   quadratically, and halving them slows Newton down (measured: 110 vs 24
//   iterations on the thick-cylinder test at K = 1e4 μ). A residual-norm test
//   is worse still: the first full step there raises |R|_2 70-fold.
// * "off": plain Newton (an inverted full step fails the attempt).
// If no η passes, the admissible trial with the smallest |g(η)/g(0)| is taken
// and the growth/iteration limits decide (then the step is cut back as
// without line search). Trials assemble the residual only (about 1/30 of the
// cost of a tangent assembly at 2,744 nodes); the tangent is assembled at the
// accepted point only when Newton goes on from it, so the iteration that
// converges assembles no tangent (issue 15; the iterates are unchanged).
//
// Methods (NewtonOptions::method; issue 15, an extension):
// * "auto" (default): "newton_krylov" when linear_solver is "auto", the tangent symmetric and the
//   problem has at least method_auto_nodes nodes (where one factorization per Newton iteration
//   dominates the time); "direct" otherwise (so small problems, and every test and golden
//   result below that size, keep the exact-tangent numbers).
// * "direct" (default): the exact tangent K, solved by linear_solver: full Newton steps.
// * "newton_krylov": GMRES (newton_krylov.hpp, right-preconditioned) on the exact tangent K,
//   preconditioned by the CHOLMOD LL^T factor of the projected tangent K+ (assembly.hpp: each
//   cell's material tangent clamped to its positive semidefinite part; SPD with penalty
//   constraints even where K is indefinite, e.g. fibres on the descending limb). GMRES stops
//   at the forcing term of inexact Newton: the step kind is "inexact" for the exit test.
// * "modified": the factor of K+ is the Newton matrix (modified Newton: linearly converging,
//   a descent direction of the energy for potential problems): step kind "inexact"; its
//   iteration limit is max_iterations_modified.
// Factor reuse: the K+ factor is kept across Newton iterations and load steps of one solve and
// refreshed when it has gone stale: a GMRES solve needing more than refactor_krylov_iterations
// iterations (the next iteration refactors), a GMRES solve that fails to converge (refactor at
// once and retry), or, for "modified", a residual contraction |R_k| / |R_{k-1}| above
// refactor_contraction, or (newton_krylov) the excess-iteration rule below. A solve (solve_newton call) starts with a fresh factor unless the caller
// passes one: a quasi-static sequence (sequence.hpp) keeps its factor across output times (the
// policy above refreshes it) and, when sequence_refactor_every > 0, forces a refactorization at
// every output index k with k % sequence_refactor_every == 0 (default 0: never forced); its
// checkpoints carry the state the factor was made at, so a resumed run re-makes the same factor
// and equals the uninterrupted one bit for bit.
// Excess-iteration rule (issue 19; refactor_excess = x > 0): a factor's first GMRES solve sets its
// convergence rate r (decades of residual reduction per iteration); every later solve on it adds
// max(0, its - d / r) to the factor's excess, d = that solve's decades; once the excess reaches
// E = x C the factor is stale (the next iteration refactors), C the factorization's cost in GMRES
// iterations estimated from the factor's flops and nonzeros (ProjectedFactor::cost_iterations:
// 52 at the 3D-1 size, 23 at 1,485 nodes, more for larger models: it never fired on the 31^3
// isometric ramp, whose u is bit-identical with the rule off). So the factor is refreshed when
// the GMRES work it has cost beyond a fresh factor's would have paid for a new one (the rent-or-buy
// rule: at most twice the best refresh schedule's cost). The rule counts iterations and flops, not
// seconds (results do not depend on the load), and the sequence checkpoint carries r and the excess
// (bit-identical resume). Measured on the pipeline's T5 mechanics
// (bench pipeline_full_estimate's activation, all 201 output times, machine load 2-3): with the
// 30-iteration threshold alone, 2 factorizations served the interval at 17 GMRES iterations per
// Newton step (4,562 in all, 329 s wall); with E = 50, 12 factorizations and 1,000 GMRES iterations
// (216 s wall), the same 307 Newton iterations, forces within 1.5e-10 relative. A fresh K+ factor at
// the state it solves converges in 1-4 iterations there (6-11 decades). Idle, with the quadratic start
// (bench pipeline_mechanics_interval): 145.6 s against 245.6 s wall with the rule off, 957 against
// 4,063 GMRES iterations. Plain newton_krylov ramps (10 load steps, isometric): 21^3 14.1 s against
// 13.0 s (one more factorization, 115 against 150 GMRES iterations), 31^3 identical.
// Krylov -> direct rule (issue 15): every GMRES solve stops after direct_krylov_iterations (60)
// iterations if it has not converged by then (before: solver_options.max_iterations, 2000). With a
// reused factor that is a stale factor: it is refreshed at once and GMRES tried again (as for a
// GMRES failure before). With a FRESH factor (made at the state it solves at) that Newton step is
// solved with the exact tangent by linear_solver (a "direct" step: full Newton), and so are the
// later steps of the solve and, in a sequence, of the later output times, until the factor is next
// refactored (a forced sequence refactorization, sequence_refactor_every; then Krylov steps are
// tried again). 60 iterations (two triangular solves with the factor each, plus restarted
// GMRES(50)'s Gram-Schmidt work) cost about one factorization at the 10^3-10^4-node sizes, so a
// fresh factor that needs more preconditions K poorly there, and one more refactorization would
// cost as much as the exact step. Measured before the rule: the 1,332-node calf phantom (tendon,
// aponeurosis, fat and muscle: a high stiffness contrast) took 6,499 GMRES iterations over 25 Newton
// steps with 6 refactorizations (303 s CPU against 77 s direct); a 5^3 block with two tendon layers
// under the active muscle (tests) needs 276 over 17 solves with a fresh factor converging in 1-3.
// Measured with the rule (load 8-14, same period): the phantom's newton_krylov run 77.7 s CPU, 127
// GMRES iterations, every Newton step direct (direct_fallbacks 38), against 66.9 s for "direct",
// the same force 192.548 N; on the homogeneous isometric blocks (512, 3,375 nodes) no solve comes near
// the limit, so their runs are unchanged bit for bit; on the stretched descending-limb block (125
// nodes) a reused factor's solve passes it and is refreshed earlier: u within 6.1e-7 of the direct
// solve (8.3e-7 before). The rule counts iterations, not seconds: a timed rule would make results
// depend on the machine's load (and a resumed sequence differ from the uninterrupted one). Each step
// it solves is counted in NewtonResult::direct_fallbacks (and in fallback_steps); the sequence
// checkpoint carries the rule's state (factor_direct), so a resume stays bit-identical. With
// direct_krylov_iterations >= solver_options.max_iterations the rule is off (the policy before it).
// Every refactorization is counted (NewtonResult::refactorizations). K+ is assembled only when a
// factorization is due (no factor yet, or the policy marked it stale before the assembly; when the
// policy decides after it, the state is re-assembled with K+): the per-cell eigen-decompositions
// cost about as much as the rest of the assembly.
// Fallbacks (each step taken by one is counted in NewtonResult::fallback_steps, and a failing
// attempt's message names them):
// * "modified": when a factor made at the last state does not reduce the residual, the rest of
//   the attempt takes Krylov steps (GMRES on K, as "newton_krylov"). Where K has negative
//   curvature (fibres on the descending limb: the equilibrium is a saddle of the energy) the
//   modified iteration cannot converge with any SPD matrix M: M^-1 K has the inertia of K
//   (Sylvester), so I - η M^-1 K has eigenvalues 1 + η|μ| > 1 for every step length η
//   (measured on the 125-node stretched block: 8 negative μ, the smallest -8.9).
// * "newton_krylov": a GMRES solve that fails with a fresh factor takes the descent direction
//   -K+^-1 R instead (R.Δu < 0 for the SPD K+: downhill in the energy of a potential problem),
//   with the "slope" line-search test whatever line_search says.
// * both: a K+ that CHOLMOD finds not positive definite (rigid modes are checked before, so a
//   term or material with negative stiffness no cell projection removes) makes the rest of the
//   attempt use the exact tangent and linear_solver (the "direct" step).
// When every fallback fails, the step is cut back as any failed attempt; the run then returns the
// last converged state (converged = false) with the reason and the fallbacks in the message.
//
// Predictor (NewtonOptions::predictor; issue 15, an extension): where each attempt of a load step
// starts. "none" (default): at the last converged state u_k (at s_k). "secant": extrapolated along
// the last converged increment, u_k + (s - s_k)/(s_k - s_{k-1}) (u_k - u_{k-1}), once two converged
// states exist (so the first step, and a one-step path such as a sequence's output time, start at
// u_k unless a cut-back made a second state); an extrapolated start that does not assemble (a cell
// inverts) is replaced by u_k. With the activation driving, F_ref keeps |R(u_k)| at the new s (the
// unbalanced active force the step is loaded by), so the exit test is the one without predictor.
// Not the default: on the stretched block it does not remove the cut-backs (343 nodes: 96
// iterations and 1 cut-back against 100 and 1; 125 nodes: cut-backs where "none" has none).
// "tangent" (round 7): the Euler step along the equilibrium path, u_k + du with
// K du = -(R(u_k; s) - R(u_k; s_k)) = -dR/ds (s - s_k) (loads and activation enter R linearly, so
// the difference of two residual evaluations at u_k is the path derivative times the step),
// K the exact tangent near u_k: the factor the direct solver holds from the last converged
// step's last iteration (no new factorization; after a failed attempt, or before the first one,
// K is assembled and factored at u_k, s_k once), or for newton_krylov / modified GMRES on the
// last converged step's last tangent preconditioned by the K+ factor (no predictor when neither
// exists). The predicted start is taken when it assembles (no inverted cell, finite residual);
// otherwise the increment is halved (at most line_search_max times), then u_k. Newton then goes
// on from it as usual; F_ref keeps |R(u_k; s)| as with "secant".
//
// Load-step control (NewtonOptions::load_step_control; round 7, an extension): "fixed" (default)
// takes each of the load_steps steps whole and halves it only when an attempt fails (a cut-back).
// "adaptive": the sub-step size carries over from step to step, is never larger than
// 1/load_steps, and follows the last converged sub-step's Newton iterations it and the contraction
// of its Newton increments theta = max_k |du_k| / |du_k-1|: h_next = h min(clamp(step_target_iterations
// / it, 1/2, 2), clamp(sqrt(0.25 / theta), 1/2, 2)) (Deuflhard's rule; grow after fast convergence,
// shrink BEFORE an attempt fails), floored at 2^-max_cutbacks / load_steps; and an attempt whose
// residual contracts by less than 1/2 in an iteration past step_target_iterations is abandoned
// then (it would stall until max_iterations) and halved like any failed attempt (a cut-back).
// The output is the same as "fixed": one converged state per load step s = k / load_steps
// (sub-steps are not stored); NewtonResult::steps_taken counts converged sub-steps, attempts
// every attempt (converged or not), cutbacks the failed ones. Where no step is slow (the isometric
// ramps) the sub-steps are the load steps and the results those of "fixed" bit for bit.
// Measured on the stretched block (round 7, direct, one thread; bench mechanics_scale's docstring):
// neither the tangent predictor nor the step control makes the descending-limb path cheap. The
// controller removes most cut-backs by taking 3-5x more, smaller steps past s = 0.6 (the increments'
// contraction stays near 1 there: Newton is never in its quadratic regime near those saddles), so
// the iteration count grows; the predictor saves ~1 iteration per smooth step. Not the defaults.
//
// The descending limb (issue 15, measured; bench mechanics_scale's docstring has the figures): the
// block stretched 50 % along its fibres, 10 load steps. The converged equilibria from s = 0.7 on
// are saddles: the constrained exact tangent has 1, 4, 5, 8 negative eigenvalues at s = 0.7 ... 1.0
// on 125 nodes and 1, 10, 15, 20 on 343 (smallest -4.5e-3 ... -0.58), the count growing with the
// resolution (strain softening of the active fibres past lambda_ofl), while K+ stays SPD; the
// fibre stretch concentrates in the layers past the optimum (343 nodes, s = 0.6 -> 1.0: bottom
// layer 1.11 -> 1.15, top 1.35 -> 1.66). No descent method (modified Newton, K+ directions, a
// trust region on the energy) converges TO a saddle; full Newton does, inside a basin that past
// s = 0.7 is smaller than a 0.1 load step: those steps converge after cut-backs (direct: 125 nodes
// 54 iterations, 0 cut-backs; 343 nodes 121, 3; 1,331 nodes 228, 10). Tried and not adopted: the
// slope test of the line search on the direct steps whose K is indefinite (Cholesky fails):
// 343 nodes 100 iterations, 1 cut-back, but 1,331 nodes 267 and 8 (one thread; 211 and 10 without
// it, more work); line_search "slope"
// on every step: 343 nodes 83 and 1 (it slows the nearly incompressible ramps down, above).
//
// A term with a non-symmetric tangent (the follower pressure, pressure.hpp)
// makes "auto" treat the matrix as general (UMFPACK); "cholmod"/"ldlt" are refused.
#pragma once
#include <cstdint>
#include <string>
#include <vector>
#include "myoscale/core/progress.hpp"
#include "myoscale/mechanics/linear_solvers.hpp"
#include "myoscale/mechanics/problem.hpp"

namespace myoscale::mechanics {

struct NewtonOptions {
    int load_steps = 16;
    int max_iterations = 25;        ///< linear solves per step (SPEC.md §8)
    double tol_R = 1e-8;
    double tol_u = 1e-10;
    int max_cutbacks = 5;           ///< halvings per load step
    int growth_limit = 3;           ///< successive |R| increases that count as divergence
    double spacing = 1.0;           ///< s (cm) in the |Δu| criterion
    std::string linear_solver = "auto";
    LinearSolverOptions solver_options;
    int threads = 0;
    bool store_states = true;       ///< keep u at every converged load step
    ProgressFn progress;            ///< (steps done, load_steps) after every load step
    std::string line_search = "safeguard";  ///< "off", "safeguard" or "slope" (see above)
    int line_search_max = 6;        ///< halvings of η: η >= 2^-line_search_max
    double line_search_slope = 0.8; ///< ψ: accept η when g(η)/g(0) >= -ψ
    std::string method = "auto";    ///< "auto", "direct", "newton_krylov" or "modified" (see above)
    /// "auto": newton_krylov from this many nodes. Homogeneous active block (bench mechanics_scale):
    /// direct/newton_krylov time 0.93 at 512, 1.30 at 1000, 2.46 at 3375 nodes; but the 1332-node calf
    /// phantom (tendon, aponeurosis, fat, muscle: a high stiffness contrast) takes 0.30 (direct 77 s CPU,
    /// newton_krylov 303 s: ~260 GMRES iterations per Newton step on the stale projected factor), so
    /// the switch stays where one factorization per iteration clearly dominates. With the Krylov -> direct
    /// rule (above; round 5, load ~11-14, CPU s): the phantom 77.7 newton_krylov vs 66.9 direct (0.86), a
    /// homogeneous 1,000-node ramp 2.46 vs 4.66 (1.89): 1000 would now pay off; not changed here (it moves
    /// every 1,000-4,095-node model and test off the exact-tangent path: the lead's call at merge).
    int method_auto_nodes = 4096;
    int refactor_krylov_iterations = 30;   ///< refactor K+ after a GMRES solve needing more iterations
    /// the excess-iteration rule (above): refactor K+ once its GMRES solves have taken this multiple
    /// of a factorization's estimated cost (in GMRES iterations) beyond a fresh factor's rate; 0: off
    double refactor_excess = 1.0;
    /// the Krylov -> direct rule (above): a GMRES solve still unconverged after this many iterations makes
    /// the step (and the later ones, until the next refactorization) a direct one
    int direct_krylov_iterations = 60;
    double refactor_contraction = 0.5;     ///< "modified": refactor when |R_k| > this x |R_{k-1}|
    int max_iterations_modified = 200;     ///< "modified": linear solves per step (linear convergence)
    /// sequences: refactor K+ at output indices k % this == 0; 0 (default): never forced, the Krylov-count
    /// policy alone refreshes it (bench mechanics_sequence: forcing it every output costs ~7x per output;
    /// a factor kept from the first output served alpha 0.1 -> 0.70 over 40 outputs with 2 -> 6 GMRES
    /// iterations per solve at 2,744 nodes, never reaching refactor_krylov_iterations)
    int sequence_refactor_every = 0;
    /// inexact Newton: a Krylov solve stops at forcing x tol_R F_ref / |R| (relative). 0.03: the last
    /// iterate lands ~30x below the residual test, so u matches the exact-tangent direct solve to
    /// 8.3e-7 on the stretched 125-node block (2.5e-6 at 0.1) for 21 % more GMRES iterations there
    /// and 8 % more in the 2,744-node sequence (bench mechanics_scale / mechanics_sequence)
    double forcing = 0.03;
    /// the start of each load-step attempt (see "Predictor" above): "none" (the last converged state),
    /// "secant" (extrapolated along the last converged increment) or "tangent" (the Euler step -K^-1 dR/ds ds)
    std::string predictor = "none";
    /// "fixed" (whole load steps, halved on failure) or "adaptive" (sub-step size from the last
    /// step's Newton iterations; see "Load-step control" above)
    std::string load_step_control = "fixed";
    /// "adaptive": the Newton iterations per sub-step it aims at (grow below, shrink above)
    int step_target_iterations = 6;
};

struct ProjectedFactor;  // newton_krylov.hpp

/// InputError unless the options are in range.
void validate(const NewtonOptions& options);

/// The load path of one solve (see above). alpha0/alpha1 per cell; empty = 0.
struct LoadPath {
    double load0 = 0.0, load1 = 1.0;
    std::vector<double> alpha0, alpha1;
    /// A lower bound of the predictor residual in F_ref when the activation drives (a sequence
    /// starting from an extrapolated state passes |R| at the last converged state; sequence.hpp).
    double predictor_residual = 0.0;
    /// The residual-only state (SystemState without K) at u0 at the end of the path, when the caller
    /// has it (a sequence's predictor checks): the path's first full-step attempt starts from it
    /// instead of assembling at u0 again (it assembles the tangent only if it does not converge there;
    /// iterates unchanged). Null: assemble. Not owned; must outlive the solve.
    const SystemState* start = nullptr;
    /// The plain solve: λ 0 -> 1, α 0 -> the problem's activation.
    static LoadPath ramp(const MechanicsProblem& problem);
    double load_at(double s) const { return load0 + s * (load1 - load0); }
    /// α(s) per cell (empty when alpha1 is empty).
    std::vector<double> alpha_at(double s) const;
    /// The activation changes along the path (F_ref then includes the predictor residual).
    bool activation_drives() const;
};

/// One Newton iteration, for the history.
struct NewtonRecord {
    int step = 0;            ///< load step (1-based)
    double load = 0.0;       ///< path position s tried (= the load factor of a plain solve)
    int iteration = 0;       ///< 0 = residual at the predictor
    double residual = 0.0;   ///< |R|_inf
    double f_ref = 0.0;
    double increment = 0.0;  ///< |Δu|_inf of the solve that followed (0 if none)
    double step_factor = 0.0;  ///< η applied to that Δu (1 = full Newton step; 0 if none)
};

struct NewtonResult {
    bool converged = false;
    bool interrupted = false;             ///< stopped by Ctrl-C (core/interrupt.hpp); u is the last converged state
    std::string message;
    VectorXd u;                           ///< last converged state
    double load = 0.0;                    ///< its path position s (= load factor of a plain solve)
    std::vector<double> step_loads;       ///< s of each converged load step
    std::vector<int> step_iterations;     ///< Newton iterations of each (summed over substeps)
    std::vector<VectorXd> states;         ///< u of each converged load step (store_states)
    std::vector<double> reactions;        ///< steps x sets x 3 (the problem's penalty sets, in order)
    std::vector<NewtonRecord> history;
    int cutbacks = 0;                     ///< failed attempts (each halves the sub-step)
    int steps_taken = 0;                  ///< converged sub-steps (load_steps when nothing was cut)
    int attempts = 0;                     ///< every attempt, converged or not (= steps_taken + cutbacks + a last failure)
    int predictor_factorizations = 0;     ///< "tangent": factorizations of K made for the predictor alone
    std::string linear_backend;
    double assembly_seconds = 0.0, factorize_seconds = 0.0, solve_seconds = 0.0;
    std::string method;                   ///< NewtonOptions::method used
    Index refactorizations = 0;           ///< factorizations of K+ ("newton_krylov", "modified")
    Index krylov_iterations = 0;          ///< GMRES iterations, all solves ("newton_krylov")
    Index projected_cells_max = 0;        ///< most cells whose material tangent was clamped, one K+ assembly
    Index fallback_steps = 0;             ///< Newton steps taken by a fallback (newton.hpp), not the method
    Index direct_fallbacks = 0;           ///< of those: exact-tangent steps of the Krylov -> direct rule
};

/// The method "auto" resolves to for this problem ("direct", "newton_krylov" or "modified").
std::string resolved_method(const MechanicsProblem& problem, const NewtonOptions& options);

/// The linear solver Newton would use for this problem and these options.
std::unique_ptr<LinearSolver> make_newton_solver(const MechanicsProblem& problem, const NewtonOptions& options);

/// Newton along `path` from u0 (empty: zero) in options.load_steps steps. solver: reuse one
/// (its symbolic analysis) across calls, or null to make one.
/// factor: the K+ factor to use and keep (methods newton_krylov / modified), or null for a fresh one.
NewtonResult solve_newton(const MechanicsProblem& problem, const LoadPath& path, const NewtonOptions& options,
                          const VectorXd& u0 = VectorXd(), LinearSolver* solver = nullptr,
                          ProjectedFactor* factor = nullptr);

/// The plain solve: path LoadPath::ramp(problem) from u0.
NewtonResult solve_newton(const MechanicsProblem& problem, const NewtonOptions& options,
                          const VectorXd& u0 = VectorXd());

}  // namespace myoscale::mechanics
