// Newton-Raphson with load stepping and step cut-back (SPEC.md §8); see newton.hpp.
#include "myoscale/mechanics/newton.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <functional>
#include <limits>
#include <sstream>

#include "myoscale/core/errors.hpp"
#include "myoscale/core/interrupt.hpp"
#include "myoscale/mechanics/newton_krylov.hpp"

namespace myoscale::mechanics {

namespace {

/// Inexact Newton: a Krylov step need only bring the linearised residual the factor
/// o.forcing (0.1: a decade) below the convergence threshold tol_R F_ref, capped at 1e-2
/// (linear convergence at worst) and floored at 1e-8: tighter targets stall at round-off on
/// penalised tangents (NL-3: CG/IC stalls near 1.2e-9 relative after 2,000 iterations, 43
/// iterations reach 1e-7).
double forcing_term(const NewtonOptions& o, double f_ref, double rn) {
    const double lo = std::max(o.solver_options.tol, 1e-8);
    const double hi = std::max(lo, 1e-2);
    return std::clamp(o.forcing * o.tol_R * f_ref / rn, lo, hi);
}
using Clock = std::chrono::steady_clock;
double seconds_since(Clock::time_point t0) {
    return std::chrono::duration<double>(Clock::now() - t0).count();
}

struct Attempt {
    bool converged = false;
    std::string reason;
    VectorXd u;
    int iterations = 0;
    std::string inverted;  ///< a line-search trial that inverted a cell (kept for the failure message)
    std::string fallback;  ///< what the fallbacks of newton.hpp replaced in this attempt (for the message)
    // for the tangent predictor (newton.hpp) of the next load step:
    VectorXd R;            ///< the residual at the converged state
    SparseMatrixCSC K;     ///< keep_tangent: the last exact tangent assembled (freed before the next one)
    bool factored = false;  ///< the linear solver factored an exact tangent in this attempt
};

/// The problem at one path position s: λ(s) and α(s) evaluated once per attempt.
struct Problem {
    const MechanicsProblem& problem;
    double load;
    std::vector<double> alpha;
    bool activation_drives;
    ProjectedFactor* pf = nullptr;  ///< methods newton_krylov / modified: the K+ factor
    double predictor_residual = 0.0;  ///< LoadPath::predictor_residual (first attempt of the path only)
    const SystemState* start = nullptr;  ///< LoadPath::start (first attempt of the path only)
    LoadPoint at() const { return {load, alpha.empty() ? nullptr : &alpha}; }
    /// K+ is assembled only when a factorization is due (no factor yet, or the policy marked
    /// it stale): its per-cell eigen-decompositions cost as much as the rest of the assembly.
    bool projection_due() const { return pf && (!pf->valid || pf->stale); }
};

bool has_projection(const SystemState& s) { return s.projected && s.K_spd.rows() > 0; }
bool has_tangent(const SystemState& s) { return s.K.rows() > 0; }

/// Assemble at u (with K+ when due, or when force_projection); false (with reason) when a cell inverts.
/// tangent = false: the residual only (line-search trials: K is assembled once the trial is accepted
/// and has not converged, has_tangent(); a residual costs about 1/30 of a tangent assembly).
bool assemble_at(const Problem& P, const NewtonOptions& o, const VectorXd& u, double, SystemState& s,
                 NewtonResult& res, std::string& reason, bool force_projection = false, bool tangent = true) {
    const auto t0 = Clock::now();
    s.projected = tangent && (force_projection || P.projection_due());
    if (!s.projected) s.K_spd = SparseMatrixCSC();  // never a K+ left over from another state
    if (!tangent) s.K = SparseMatrixCSC();          // never a K left over from another state
    try {
        P.problem.assemble(u, P.at(), tangent, s, o.threads);
        res.projected_cells_max = std::max(res.projected_cells_max, s.projected_cells);
    } catch (const InvertedConfigurationError& e) {
        res.assembly_seconds += seconds_since(t0);
        reason = std::string("inverted configuration (det F <= 0): ") + e.what();
        return false;
    } catch (const NumericalError& e) {
        res.assembly_seconds += seconds_since(t0);
        reason = std::string("numerical overflow: ") + e.what();
        return false;
    }
    res.assembly_seconds += seconds_since(t0);
    return true;
}

/// Backtracking line search along du from (u, s) (see newton.hpp): the first eta in
/// {1, 1/2, ...} whose trial assembles (no inverted cell) with a finite residual and, in mode
/// "slope", whose slope ratio g(eta)/g(0), g(eta) = R(u + eta du)·du, is >= -line_search_slope.
/// On success u and s hold the accepted trial and eta its step factor; false when every trial
/// inverted a cell or had a non-finite residual. descent: the step is the descent-direction
/// fallback (newton.hpp), which takes the "slope" test whatever the mode.
bool line_search(const Problem& P, const NewtonOptions& o, double load, const VectorXd& du, VectorXd& u,
                 SystemState& s, double& eta, NewtonResult& res, std::string& reason, std::string& inverted,
                 bool descent = false) {
    // a descent-direction fallback step always takes the slope test (energy along du)
    const bool off = o.line_search == "off" && !descent, slope = o.line_search == "slope" || descent;
    const double g0 = s.R.dot(du);
    double best_score = std::numeric_limits<double>::infinity(), best_eta = 0.0, trial_eta = 1.0;
    SystemState best, trial;
    for (int k = 0; k <= o.line_search_max; ++k, trial_eta *= 0.5) {
        std::string why;
        double ratio = std::numeric_limits<double>::quiet_NaN();
        if (assemble_at(P, o, u + trial_eta * du, load, trial, res, why, false, false)) {
            const double g = trial.R.dot(du);
            ratio = (g0 != 0.0) ? g / g0 : 0.0;
            if (!std::isfinite(g) || !trial.R.allFinite()) ratio = std::numeric_limits<double>::quiet_NaN();
        } else {
            reason = why;
            if (why.rfind("inverted", 0) == 0) inverted = why;
        }
        const bool finite = std::isfinite(ratio);
        const bool accept = finite && (!slope || ratio >= -o.line_search_slope);
        // fallback choice: the finite trial closest to the stationary point along du
        const double score = finite ? std::fabs(ratio) : std::numeric_limits<double>::infinity();
        if (accept || score < best_score) {
            best_score = accept ? -1.0 : score;
            best_eta = trial_eta;
            std::swap(best, trial);
        }
        if (accept || off) break;
    }
    if (!std::isfinite(best_score)) {
        if (reason.empty()) reason = "non-finite residual at every line-search trial";
        return false;
    }
    eta = best_eta;
    u += eta * du;
    s = std::move(best);
    return true;
}

/// The exit test of newton.hpp, by step kind: full Newton (SPEC.md §8), or an inexact /
/// linearly converging step whose increment test uses the contraction estimate ρ/(1−ρ)|Δu|.
/// last_du and prev_du are the accepted increments (η Δu) of the last two steps.
bool converged(const NewtonOptions& o, double rn, double f_ref, int it, double last_du, double prev_du,
               bool inexact, const VectorXd& u) {
    if (rn <= o.tol_R * f_ref) return true;
    if (it == 0 || rn > 100.0 * o.tol_R * f_ref) return false;
    const double scale_u = std::max(u.lpNorm<Eigen::Infinity>(), o.spacing);
    if (!inexact) return last_du <= o.tol_u * scale_u;
    if (it < 2 || !(prev_du > 0.0)) return false;
    const double rho = last_du / prev_du;
    return rho < 1.0 && rho / (1.0 - rho) * last_du <= o.tol_u * scale_u;
}

/// How the step of an iteration is taken: the method's own step (Krylov: GMRES on K
/// preconditioned by the K+ factor; Modified: the K+ factor as the Newton matrix; Direct: the
/// exact tangent by the linear solver) or a fallback of newton.hpp (Descent: -K+^-1 R).
enum class Step { Krylov, Modified, Descent, Direct };

/// The K+ factorization failed (not positive definite): the attempt falls back to Direct.
struct ProjectionFailed : SolverError {
    using SolverError::SolverError;
};

/// Threads of GMRES's products with K (BlockSpmv): 1. Two threads took 2.5x the CPU and wall of one
/// on the loaded machine (load 7-10, 3D-1 tangent, 9.8 M nonzeros: 24 against 9.7 ms CPU a product);
/// not measured idle.
constexpr int kGmresThreads = 1;

/// The step of methods newton_krylov / modified (newton.hpp): du from the K+ factor pf, kept
/// or refreshed by the policy of newton.hpp; fresh = the factor was made at this state.
/// kind: Krylov or Modified on entry; Descent on return when GMRES failed with a fresh
/// factor (the fallback step -K+^-1 R; why says what failed); Direct (no du) when the Krylov ->
/// direct rule fired (a fresh factor, direct_krylov_iterations reached; pf.direct set). ensure() gives s its K+ when
/// the assembly skipped it. Throws ProjectionFailed when K+ is not positive definite.
VectorXd projected_step(const NewtonOptions& o, SystemState& s, double tol, ProjectedFactor& pf,
                        NewtonResult& res, Step& kind, bool& fresh, std::string& why,
                        const std::function<void()>& ensure) {
    fresh = false;
    const auto refactor = [&] {
        ensure();
        const double before = pf.factorize_seconds;
        try {
            pf.refactor(s.K_spd);
        } catch (const SolverError& e) {
            throw ProjectionFailed(std::string("the projected tangent K+ is not positive definite (") + e.what() +
                                   ")");
        }
        res.factorize_seconds += pf.factorize_seconds - before;
        ++res.refactorizations;
        fresh = true;
    };
    if (!pf.valid || pf.stale) refactor();
    const auto t0 = Clock::now();
    if (kind == Step::Modified) {
        VectorXd du = pf.solve(-s.R);
        res.solve_seconds += seconds_since(t0);
        return du;
    }
    const auto M = [&](const VectorXd& v, VectorXd& out) { pf.apply(v, out); };  // the factor once, unchecked
    const Index restart = o.solver_options.gmres_restart, max_it = o.solver_options.max_iterations;
    // the Krylov -> direct rule (newton.hpp): a GMRES solve gets direct_krylov_iterations at most
    const Index cap = o.direct_krylov_iterations < max_it ? o.direct_krylov_iterations : max_it;
    VectorXd du;
    GmresResult g = gmres_right(s.K, M, -s.R, du, tol, restart, cap, kGmresThreads);
    res.krylov_iterations += g.iterations;
    if (!g.converged && !fresh) {  // a stale factor: refresh it and try once more
        res.solve_seconds += seconds_since(t0);
        refactor();
        const auto t1 = Clock::now();
        g = gmres_right(s.K, M, -s.R, du, tol, restart, cap, kGmresThreads);
        res.krylov_iterations += g.iterations;
        res.solve_seconds += seconds_since(t1);
    } else {
        res.solve_seconds += seconds_since(t0);
    }
    if (!g.converged && cap < max_it) {  // a fresh factor as costly as a factorization: the exact tangent
        std::ostringstream msg;
        msg << "GMRES with a fresh factor of the projected tangent had relative residual " << g.residual
            << " after " << g.iterations << " iterations (direct_krylov_iterations)";
        why = msg.str();
        kind = Step::Direct;
        pf.direct = true;
        return VectorXd();
    }
    if (!g.converged) {  // fallback: the descent direction of the energy (K+ SPD: R.du < 0)
        std::ostringstream msg;
        msg << "GMRES (preconditioned by the projected tangent's factor) did not reach " << tol << " in "
            << g.iterations << " iterations (relative residual " << g.residual << ")";
        why = msg.str();
        kind = Step::Descent;
        const auto t2 = Clock::now();
        du = pf.solve(-s.R);
        res.solve_seconds += seconds_since(t2);
        return du;
    }
    if (g.iterations > o.refactor_krylov_iterations) pf.stale = true;
    if (g.converged && pf.count_excess(g.iterations, g.residual, o.refactor_excess * pf.cost_iterations))
        pf.stale = true;
    return du;
}

Attempt newton_step(const Problem& P, LinearSolver& solver, ProjectedFactor* pf, const NewtonOptions& o,
                    int step, double load, const VectorXd& u0, NewtonResult& res) {
    const bool abandon_slow = o.load_step_control == "adaptive";
    const bool keep_tangent = pf && o.predictor == "tangent";  // GMRES on it for the next step's predictor
    Attempt a;
    a.u = u0;
    SystemState s;
    if (P.start) {  // the caller's residual at u0 (LoadPath::start): the tangent follows if Newton goes on
        s.R = P.start->R;
        s.f_ext = P.start->f_ext;
        s.f_pen = P.start->f_pen;
    } else if (!assemble_at(P, o, a.u, load, s, res, a.reason)) {
        return a;
    }
    double prev = 0.0, last_du = 0.0, prev_du = 0.0, r0 = 0.0;
    int growth = 0;
    bool inexact = false;  // the last step came from an iterative (inexact) solve
    // the method's step, switched by the fallbacks of newton.hpp for the rest of this attempt
    // (a factor on which the Krylov -> direct rule fired serves no more steps until it is refactored)
    Step mode = !pf || (pf->direct && pf->valid && !pf->stale) ? Step::Direct
                : o.method == "modified"                    ? Step::Modified
                                                            : Step::Krylov;
    bool fresh = false;   // the last step's K+ factor was made at the state it started from
    const auto note = [&](const std::string& what, const std::string& detail) {  // each kind once, first detail
        if (a.fallback.find(what) == std::string::npos)
            a.fallback += (a.fallback.empty() ? "" : "; ") + what + (detail.empty() ? "" : " (" + detail + ")");
    };
    for (int it = 0;; ++it) {
        check_interrupt("Newton iteration");
        const double rn = s.R.lpNorm<Eigen::Infinity>();
        // SPEC.md §8 reference force. SPEC's F_ref has no activation term: with a ramped
        // activation the step is loaded by the active stress, so the predictor residual
        // (the unbalanced active force) joins the reference; otherwise a free contraction
        // would be "converged" at u^n (F_ref = 0) or never converge (F_ref ~ round-off).
        // The external force includes the follower pressure at the current iterate.
        if (it == 0) r0 = std::max(rn, P.predictor_residual);
        double f_ref = std::max(s.f_ext.lpNorm<Eigen::Infinity>(), s.f_pen.lpNorm<Eigen::Infinity>());
        if (P.activation_drives) f_ref = std::max(f_ref, r0);
        NewtonRecord rec{step, load, it, rn, f_ref, 0.0, 0.0};
        a.iterations = it;
        if (!std::isfinite(rn)) {
            res.history.push_back(rec);
            a.reason = "numerical overflow: non-finite residual";
            return a;
        }
        if (f_ref == 0.0 || converged(o, rn, f_ref, it, last_du, prev_du, inexact, a.u)) {
            // f_ref == 0: nothing loads the body, converged at u^n
            res.history.push_back(rec);
            a.converged = true;
            a.R = std::move(s.R);
            return a;
        }
        growth = (it > 0 && rn > prev) ? growth + 1 : 0;
        if (mode == Step::Modified && it > 0) {
            if (fresh && rn > prev) {
                // a factor of K+ made at the last state did not reduce the residual: K has
                // directions of negative curvature that K+ clamps, where the modified iteration
                // diverges (I - K+^-1 K has eigenvalues > 1): GMRES on K for the rest of the step
                mode = Step::Krylov;
                growth = 0;
                note("modified Newton: Krylov steps where a fresh factor of the projected tangent did not reduce "
                     "the residual", "");
            } else if (rn > o.refactor_contraction * prev) {
                pf->stale = true;
            }
        }
        // load_step_control "adaptive" (newton.hpp): past step_target_iterations, a residual that
        // contracts by less than 1/2 abandons the attempt now (it would stall to max_iterations)
        if (abandon_slow && mode != Step::Modified && it > o.step_target_iterations && rn > 0.5 * prev) {
            res.history.push_back(rec);
            a.reason = "residual contracted by less than 1/2 past step_target_iterations (adaptive load steps)";
            return a;
        }
        prev = rn;
        if (growth >= o.growth_limit) {
            res.history.push_back(rec);
            a.reason = "residual grew over " + std::to_string(o.growth_limit) + " iterations";
            return a;
        }
        const int max_it = o.method == "modified" ? o.max_iterations_modified : o.max_iterations;
        if (it >= max_it) {
            res.history.push_back(rec);
            a.reason = "not converged in " + std::to_string(max_it) + " iterations";
            return a;
        }
        // the accepted line-search trial has its residual only: the tangent (and K+ when due) now
        if (!has_tangent(s)) a.K = SparseMatrixCSC();  // a kept tangent never doubles the peak memory
        if (!has_tangent(s) && !assemble_at(P, o, a.u, load, s, res, a.reason)) {
            res.history.push_back(rec);
            return a;
        }
        VectorXd du;
        Step kind = mode;
        try {
            if (mode != Step::Direct) {
                const auto ensure = [&] {  // K+ at this state when its assembly was skipped
                    std::string why;
                    if (!has_projection(s) && !assemble_at(P, o, a.u, load, s, res, why, true))
                        throw SolverError("re-assembly with the projected tangent failed: " + why);
                };
                try {
                    std::string why;
                    du = projected_step(o, s, forcing_term(o, f_ref, rn), *pf, res, kind, fresh, why, ensure);
                    if (fresh) {  // where this factor was made (a sequence checkpoint re-makes it there)
                        pf->made_u = a.u;
                        pf->made_load = P.load;
                        pf->made_alpha = P.alpha;
                    }
                    if (kind == Step::Descent) note("descent direction -K+^-1 R where GMRES failed", why);
                    if (kind == Step::Direct) {  // the Krylov -> direct rule: the exact tangent from now on
                        mode = Step::Direct;
                        note("exact tangent (direct solve) where GMRES with a fresh factor was slow", why);
                    } else {
                        inexact = true;
                        res.linear_backend = pf->solver->info().backend;
                    }
                } catch (const ProjectionFailed& e) {
                    // no SPD Newton matrix at this state: the exact tangent, solved directly, for the
                    // rest of the attempt (the next attempt tries K+ again)
                    mode = kind = Step::Direct;
                    note("exact tangent (direct solve) where K+ was not positive definite", e.what());
                }
            }
            if (kind == Step::Direct) {
                solver.factorize(s.K);
                a.factored = true;
                res.factorize_seconds += solver.info().factorize_seconds;
                if (solver.iterative()) solver.set_iterative_tolerance(forcing_term(o, f_ref, rn));
                du = solver.solve(-s.R);
                inexact = solver.iterative();
                res.solve_seconds += solver.info().solve_seconds;
                res.linear_backend = solver.info().backend;
            }
        } catch (const SolverError& e) {
            res.history.push_back(rec);
            a.reason = std::string("linear solve failed: ") + e.what();
            return a;
        }
        if (pf && kind != (o.method == "modified" ? Step::Modified : Step::Krylov)) {
            ++res.fallback_steps;
            if (kind == Step::Direct && pf->direct) ++res.direct_fallbacks;
        }
        prev_du = last_du;
        last_du = du.lpNorm<Eigen::Infinity>();
        rec.increment = last_du;
        if (!std::isfinite(last_du)) {
            res.history.push_back(rec);
            a.reason = "numerical overflow: the Newton increment is not finite (loads too large for double "
                       "precision, or a singular tangent)";
            return a;
        }
        if (keep_tangent) a.K = std::move(s.K);  // the line search reads s.R only, then replaces s
        double eta = 1.0;
        const bool ok = line_search(P, o, load, du, a.u, s, eta, res, a.reason, a.inverted, kind == Step::Descent);
        rec.step_factor = ok ? eta : 0.0;
        res.history.push_back(rec);
        if (!ok) return a;
        last_du *= eta;
    }
}
}  // namespace

/// load_step_control "adaptive" (newton.hpp): the step factor from the contraction of the last converged
/// attempt's Newton increments, theta = max_k |du_k| / |du_k-1| (its rows end the history): sqrt(theta_target /
/// theta) in [1/2, 2] (Deuflhard's rule for the predictor's step; theta ~ 1 near a singular tangent), 2 without
/// two increments.
namespace {
constexpr double kTargetContraction = 0.25;
double contraction_factor(const std::vector<NewtonRecord>& history, int iterations) {
    const std::size_t H = history.size(), m = static_cast<std::size_t>(iterations) + 1;
    double theta = 0.0;
    for (std::size_t k = H - m + 1; m >= 3 && k + 1 < H; ++k)
        if (history[k - 1].increment > 0.0) theta = std::max(theta, history[k].increment / history[k - 1].increment);
    return theta > 0.0 ? std::clamp(std::sqrt(kTargetContraction / theta), 0.5, 2.0) : 2.0;
}
}  // namespace

void validate(const NewtonOptions& o) {
    if (o.load_steps < 1) throw InputError("load_steps must be >= 1");
    if (o.max_iterations < 1) throw InputError("max_iterations must be >= 1");
    if (o.max_cutbacks < 0) throw InputError("max_cutbacks must be >= 0");
    if (!(o.tol_R > 0) || !(o.tol_u > 0)) throw InputError("tol_R and tol_u must be > 0");
    if (!(o.spacing > 0)) throw InputError("spacing must be > 0");
    if (o.line_search != "off" && o.line_search != "safeguard" && o.line_search != "slope")
        throw InputError("line_search must be 'off', 'safeguard' or 'slope'; got '" + o.line_search + "'");
    if (o.line_search_max < 0) throw InputError("line_search_max must be >= 0");
    if (o.method != "auto" && o.method != "direct" && o.method != "newton_krylov" && o.method != "modified")
        throw InputError("method must be 'auto', 'direct', 'newton_krylov' or 'modified'; got '" + o.method + "'");
    if (o.method_auto_nodes < 1) throw InputError("method_auto_nodes must be >= 1");
    if (o.refactor_krylov_iterations < 1) throw InputError("refactor_krylov_iterations must be >= 1");
    if (!(o.refactor_excess >= 0.0) || !std::isfinite(o.refactor_excess))
        throw InputError("refactor_excess must be finite and >= 0 (0: off)");
    if (o.direct_krylov_iterations < 1) throw InputError("direct_krylov_iterations must be >= 1");
    if (!(o.refactor_contraction > 0.0 && o.refactor_contraction < 1.0))
        throw InputError("refactor_contraction must be in (0, 1)");
    if (o.max_iterations_modified < 1) throw InputError("max_iterations_modified must be >= 1");
    if (o.predictor != "none" && o.predictor != "secant" && o.predictor != "tangent")
        throw InputError("predictor must be 'none', 'secant' or 'tangent'; got '" + o.predictor + "'");
    if (o.load_step_control != "fixed" && o.load_step_control != "adaptive")
        throw InputError("load_step_control must be 'fixed' or 'adaptive'; got '" + o.load_step_control + "'");
    if (o.step_target_iterations < 1) throw InputError("step_target_iterations must be >= 1");
    if (o.sequence_refactor_every < 0) throw InputError("sequence_refactor_every must be >= 0");
    if (!(o.forcing > 0.0 && o.forcing <= 1.0)) throw InputError("forcing must be in (0, 1]");
    if (!(o.line_search_slope > 0.0) || !std::isfinite(o.line_search_slope))
        throw InputError("line_search_slope must be finite and > 0");
}

LoadPath LoadPath::ramp(const MechanicsProblem& problem) {
    LoadPath p;
    p.alpha1 = problem.activation();
    return p;
}

std::vector<double> LoadPath::alpha_at(double s) const {
    std::vector<double> a(alpha1.size());
    if (alpha0.empty()) {  // s α1: bit for bit the ramp α = t α of the plain solve
        for (std::size_t L = 0; L < a.size(); ++L) a[L] = s * alpha1[L];
    } else {
        for (std::size_t L = 0; L < a.size(); ++L) a[L] = alpha0[L] + s * (alpha1[L] - alpha0[L]);
    }
    return a;
}

bool LoadPath::activation_drives() const {
    if (alpha1.empty()) return false;
    if (alpha0.empty()) return true;
    for (std::size_t L = 0; L < alpha1.size(); ++L)
        if (alpha0[L] != alpha1[L]) return true;
    return false;
}

std::unique_ptr<LinearSolver> make_newton_solver(const MechanicsProblem& problem, const NewtonOptions& o) {
    const bool follower = !problem.symmetric();
    if (follower && (o.linear_solver == "cholmod" || o.linear_solver == "ldlt"))
        throw InputError("a follower pressure makes the tangent non-symmetric; linear_solver '" + o.linear_solver +
                         "' needs a symmetric matrix: use 'auto', 'umfpack' or 'krylov'");
    LinearSolverOptions lo = o.solver_options;
    // A non-symmetric term: skip the symmetry test and go to UMFPACK directly (a nearly
    // symmetric K with a tiny pressure part must not be sent to Cholesky).
    if (follower && o.linear_solver == "auto") lo.symmetry = "general";
    return make_linear_solver(o.linear_solver, lo);
}

NewtonResult solve_newton(const MechanicsProblem& problem, const NewtonOptions& o, const VectorXd& u0) {
    return solve_newton(problem, LoadPath::ramp(problem), o, u0);
}

std::string resolved_method(const MechanicsProblem& problem, const NewtonOptions& o) {
    if (o.method != "auto") return o.method;
    const bool big = problem.n_nodes() >= o.method_auto_nodes;
    return (big && o.linear_solver == "auto" && problem.symmetric()) ? "newton_krylov" : "direct";
}

NewtonResult solve_newton(const MechanicsProblem& problem, const LoadPath& path, const NewtonOptions& options,
                          const VectorXd& u0, LinearSolver* shared_solver, ProjectedFactor* shared_factor) {
    validate(options);
    NewtonOptions o = options;
    o.method = resolved_method(problem, options);
    const Index n = 3 * problem.n_nodes();
    for (const auto* a : {&path.alpha0, &path.alpha1})
        if (!a->empty() && static_cast<Index>(a->size()) != problem.n_cells())
            throw InputError("load path: the activation must have one entry per cell");
    if (!path.alpha0.empty() && path.alpha1.empty())
        throw InputError("load path: alpha0 without alpha1");
    if (!std::isfinite(path.load0) || !std::isfinite(path.load1))
        throw InputError("load path: load factors must be finite");
    if (!(path.predictor_residual >= 0.0) || !std::isfinite(path.predictor_residual))
        throw InputError("load path: predictor_residual must be finite and >= 0");
    if (u0.size() != 0 && u0.size() != n)
        throw InputError("the initial state must have 3 n_nodes = " + std::to_string(n) + " entries, got " +
                         std::to_string(u0.size()));
    if (!u0.allFinite()) throw InputError("the initial state contains non-finite values");
    if (path.start && (path.start->R.size() != n || path.start->f_ext.size() != n || path.start->f_pen.size() != n))
        throw InputError("load path: the start state must have 3 n_nodes = " + std::to_string(n) + " entries");
    problem.check_rigid_body_modes();  // before any factorization
    std::unique_ptr<LinearSolver> own;
    if (!shared_solver) own = make_newton_solver(problem, o);
    LinearSolver& solver = shared_solver ? *shared_solver : *own;
    const bool drives = path.activation_drives();
    const bool projected = o.method != "direct";
    if (projected && !problem.symmetric())
        throw InputError("method '" + o.method + "' needs a symmetric tangent; a follower pressure makes it "
                         "non-symmetric: use method 'direct'");
    std::unique_ptr<ProjectedFactor> own_factor;
    if (projected && !shared_factor) own_factor = std::make_unique<ProjectedFactor>(o.solver_options);
    ProjectedFactor* pf = projected ? (shared_factor ? shared_factor : own_factor.get()) : nullptr;
    NewtonResult res;
    res.method = o.method;
    res.u = u0.size() ? u0 : VectorXd::Zero(n);
    auto record_step = [&](int iterations) {
        res.step_loads.push_back(res.load);
        res.step_iterations.push_back(iterations);
        if (o.store_states) res.states.push_back(res.u);
        const auto r = problem.reactions(res.u, path.load_at(res.load));
        res.reactions.insert(res.reactions.end(), r.begin(), r.end());
    };
    int step = 1;
    // the predictor (newton.hpp): the converged state before res.u and its path position
    const bool secant = o.predictor == "secant", tangent = o.predictor == "tangent";
    VectorXd u_prev;
    double s_prev = 0.0;
    // the tangent predictor: R(res.u; res.load) and (projected methods) the last converged attempt's last
    // tangent; factor_ok: the linear solver holds a factor of K near res.u (no failed attempt since)
    VectorXd R_k;
    SparseMatrixCSC K_k;
    bool factor_ok = false;
    // the tangent predictor's start for the attempt at t (newton.hpp "Predictor"): false = none (start at
    // res.u); on success start and its residual-only state st (P.start points to it)
    const auto tangent_start = [&](Problem& P, double t, VectorXd& start, SystemState& st) {
        std::string why;
        SystemState s1;
        if (!assemble_at(P, o, res.u, t, s1, res, why, false, false)) return false;
        if (drives) P.predictor_residual = std::max(P.predictor_residual, s1.R.lpNorm<Eigen::Infinity>());
        Problem P0{problem, path.load_at(res.load), path.alpha_at(res.load), drives, pf};
        if (R_k.size() != n) {
            SystemState s0;
            if (!assemble_at(P0, o, res.u, res.load, s0, res, why, false, false)) return false;
            R_k = std::move(s0.R);
        }
        const VectorXd rhs = R_k - s1.R;  // -(dR/ds)(t - s_k): loads and activation enter R linearly
        VectorXd du;
        const auto t0 = Clock::now();
        try {
            if (!pf || (pf->direct && pf->valid && !pf->stale)) {  // the exact tangent's factor
                if (!factor_ok) {  // none near res.u: K at (res.u, s_k), factored once for this and later attempts
                    SystemState s0;
                    if (!assemble_at(P0, o, res.u, res.load, s0, res, why)) return false;
                    solver.factorize(s0.K);
                    res.factorize_seconds += solver.info().factorize_seconds;
                    ++res.predictor_factorizations;
                    factor_ok = true;
                }
                if (solver.iterative()) solver.set_iterative_tolerance(std::max(o.solver_options.tol, 1e-8));
                du = solver.solve(rhs);
            } else {  // GMRES on the last converged step's last tangent, preconditioned by the K+ factor
                if (K_k.rows() != n || !pf->valid || pf->stale) return false;
                // the preconditioner of projected_step: the factor applied once, unchecked
                const auto M = [&](const VectorXd& v, VectorXd& out) { pf->apply(v, out); };
                const GmresResult g = gmres_right(K_k, M, rhs, du, std::max(o.solver_options.tol, 1e-8),
                                                  o.solver_options.gmres_restart,
                                                  std::min<Index>(o.direct_krylov_iterations,
                                                                  o.solver_options.max_iterations),
                                                  kGmresThreads);
                res.krylov_iterations += g.iterations;
            }
        } catch (const SolverError&) {
            factor_ok = false;
            res.solve_seconds += seconds_since(t0);
            return false;
        }
        res.solve_seconds += seconds_since(t0);
        if (!du.allFinite()) return false;
        double eta = 1.0;  // the safeguard: halve du until the start assembles with a finite residual
        for (int k = 0; k <= o.line_search_max; ++k, eta *= 0.5) {
            start = res.u + eta * du;
            if (assemble_at(P, o, start, t, st, res, why, false, false) && st.R.allFinite()) {
                P.start = &st;
                return true;
            }
        }
        return false;
    };
    // load_step_control "adaptive" (newton.hpp): the next sub-step's size, carried across load steps
    const bool adaptive = o.load_step_control == "adaptive";
    const double h_max = 1.0 / o.load_steps, h_min = std::ldexp(h_max, -o.max_cutbacks);
    double h_next = h_max;
    try {
        for (; step <= o.load_steps; ++step) {
            const double target = static_cast<double>(step) / o.load_steps;
            double dt = adaptive ? std::min(h_next, target - res.load) : target - res.load;
            int cuts = 0, iterations = 0;
            bool extrapolate = secant || tangent;
            while (res.load < target - 1e-14) {
                // adaptive: a sub-step that (nearly) reaches the target takes it exactly, so where no step is
                // slow the loads, and the iterates, are those of "fixed" bit for bit
                const double t = adaptive ? (res.load + dt >= target - 1e-12 ? target : res.load + dt)
                                          : std::min(target, res.load + dt);
                // the path's predictor residual belongs to its full step from u0 (not to cut-backs)
                // (and its start state, LoadPath::start, to the full step of a one-step path)
                const bool full = res.load == 0.0 && t == target;
                double pr = full ? path.predictor_residual : 0.0;
                Problem P{problem, path.load_at(t), path.alpha_at(t), drives, pf, pr,
                          full && o.load_steps == 1 ? path.start : nullptr};
                bool predicted = extrapolate && secant && u_prev.size() == n && res.load > s_prev;
                VectorXd start;
                SystemState st;  // the tangent predictor's start state (P.start)
                if (predicted) {
                    start = res.u + ((t - res.load) / (res.load - s_prev)) * (res.u - u_prev);
                    if (drives) {  // F_ref keeps the unbalanced active force at the last converged state
                        SystemState s0;
                        std::string why;
                        if (assemble_at(P, o, res.u, t, s0, res, why, false, false))
                            P.predictor_residual = std::max(pr, s0.R.lpNorm<Eigen::Infinity>());
                    }
                } else if (extrapolate && tangent) {
                    predicted = tangent_start(P, t, start, st);
                }
                ++res.attempts;
                Attempt a = newton_step(P, solver, pf, o, step, t, predicted ? start : res.u, res);
                iterations += a.iterations;
                if (a.converged) {
                    const double h = t - res.load;
                    u_prev = res.u;
                    s_prev = res.load;
                    res.u = a.u;
                    res.load = (target - t < 1e-14) ? target : t;
                    ++res.steps_taken;
                    if (tangent) {
                        R_k = std::move(a.R);
                        if (a.K.rows() == n) K_k = std::move(a.K);
                        factor_ok = factor_ok || a.factored;
                    }
                    if (adaptive) {  // grow after fast convergence, shrink after slow (before a failure)
                        const double f = std::min(std::clamp(static_cast<double>(o.step_target_iterations) /
                                                                 std::max(a.iterations, 1), 0.5, 2.0),
                                                  contraction_factor(res.history, a.iterations));
                        h_next = dt = std::clamp((f >= 1.0 ? dt : h) * f, h_min, h_max);
                    }
                    continue;
                }
                if (a.factored) factor_ok = false;  // the solver's factor is from the failed attempt's iterates
                if (predicted && a.iterations == 0) {  // the extrapolated start does not assemble: start at res.u
                    extrapolate = false;
                    continue;
                }
                if (cuts >= o.max_cutbacks) {
                    std::ostringstream msg;
                    msg << "Newton failed at load step " << step << " (load factor " << t << ") after " << cuts
                        << " step cut-backs: " << a.reason;
                    if (!a.inverted.empty() && a.reason.find("inverted") == std::string::npos)
                        msg << " (the line search backed off an " << a.inverted << ")";
                    if (!a.fallback.empty()) msg << " (fallbacks: " << a.fallback << ")";
                    msg << "; last converged load factor " << res.load;
                    res.message = msg.str();
                    // An overflow (loads or displacements beyond double precision) is not a
                    // convergence failure that a smaller step or another solver would fix.
                    if (a.reason.rfind("numerical overflow", 0) == 0) throw NumericalError(res.message);
                    return res;
                }
                ++cuts;
                ++res.cutbacks;
                dt *= 0.5;
                h_next = dt;
            }
            record_step(iterations);
            if (o.progress && !o.progress(step, o.load_steps)) {
                res.message = "stopped by the progress callback after load step " + std::to_string(step);
                return res;
            }
        }
    } catch (const Interrupted&) {  // Ctrl-C: return the last converged state, flagged
        clear_interrupt();
        res.interrupted = true;
        std::ostringstream msg;
        msg << "interrupted during load step " << step << "; last converged load factor " << res.load;
        res.message = msg.str();
        return res;
    }
    res.converged = true;
    res.message = "converged";
    return res;
}

}  // namespace myoscale::mechanics
