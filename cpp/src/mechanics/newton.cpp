// Newton-Raphson with load stepping and step cut-back (SPEC.md §8); see newton.hpp.
#include "myoscale/mechanics/newton.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <sstream>

#include "myoscale/core/errors.hpp"
#include "myoscale/core/interrupt.hpp"

namespace myoscale::mechanics {

TangentPattern system_pattern(const ScniModel& model, const PenaltyBoundary& bc, const PressureLoad* pressure) {
    if (pressure && !pressure->empty())  // rows Psi_I(x_q) x columns grad Psi_K(x_q): same node set per point
        return TangentPattern(model.n_nodes(), {&model.gradients, &bc.psi, &pressure->shape});
    return TangentPattern(model.n_nodes(), {&model.gradients, &bc.psi});
}

namespace {

/// NumericalError naming the first node whose entry of v is not finite (an overflow of `what`).
void require_finite(const VectorXd& v, const char* what) {
    for (Index i = 0; i < v.size(); ++i)
        if (!std::isfinite(v[i]))
            throw NumericalError(std::string(what) + " is not finite at node " + std::to_string(i / 3) +
                                 ", component " + std::to_string(i % 3) +
                                 " (overflow: loads or displacements too large for double precision)");
}

}  // namespace

void assemble_system(const ScniModel& model, const MaterialAssignment& materials, const PenaltyBoundary& bc,
                     const VectorXd& f_ext, const TangentPattern& pattern, const VectorXd& u, double load,
                     bool tangent, SystemState& out, int threads, const PressureLoad* pressure) {
    const Index n = 3 * model.n_nodes();
    out.R = VectorXd::Zero(n);
    out.f_pen = VectorXd::Zero(n);
    out.f_ext = VectorXd::Zero(n);
    if (tangent) out.K = pattern.zero_matrix();
    out.energy = assemble_internal(model, materials, u, load, pattern, out.R, tangent ? &out.K : nullptr, threads);
    require_finite(out.R, "the internal force");
    add_penalty(bc, u, load, out.R, &out.f_pen, &pattern, tangent ? &out.K : nullptr);
    require_finite(out.f_pen, "the penalty (Dirichlet) force");
    if (f_ext.size() == n) {
        out.R -= load * f_ext;
        out.f_ext += load * f_ext;
    }
    if (pressure && !pressure->empty())
        add_pressure(*pressure, u, load, out.R, &out.f_ext, &pattern, tangent ? &out.K : nullptr);
    require_finite(out.f_ext, "the external force");
    require_finite(out.R, "the residual");
    if (tangent) {
        const double* val = out.K.valuePtr();
        for (Index c = 0; c < out.K.outerSize(); ++c)
            for (auto p = out.K.outerIndexPtr()[c]; p < out.K.outerIndexPtr()[c + 1]; ++p)
                if (!std::isfinite(val[p]))
                    throw NumericalError("the tangent is not finite at node " + std::to_string(c / 3) +
                                         " (column " + std::to_string(c) +
                                         "; overflow: loads or displacements too large for double precision)");
    }
}

namespace {

/// Inexact Newton: a Krylov step need only bring the linearised residual a decade below
/// the convergence threshold tol_R F_ref, capped at 1e-2 (linear convergence at worst)
/// and floored at 1e-8: tighter targets stall at round-off on penalised tangents
/// (NL-3: CG/IC stalls near 1.2e-9 relative after 2,000 iterations, 43 iterations reach 1e-7).
double forcing_term(const NewtonOptions& o, double f_ref, double rn) {
    const double lo = std::max(o.solver_options.tol, 1e-8);
    const double hi = std::max(lo, 1e-2);
    return std::clamp(0.1 * o.tol_R * f_ref / rn, lo, hi);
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
};

struct Problem {
    const ScniModel& model;
    const MaterialAssignment& materials;
    const PenaltyBoundary& bc;
    const VectorXd& f_ext;
    const PressureLoad* pressure;
    const TangentPattern& pattern;
};

/// Assemble at (u, load); false (with reason) when a cell inverts.
bool assemble_at(const Problem& P, const NewtonOptions& o, const VectorXd& u, double load, SystemState& s,
                 NewtonResult& res, std::string& reason) {
    const auto t0 = Clock::now();
    try {
        assemble_system(P.model, P.materials, P.bc, P.f_ext, P.pattern, u, load, true, s, o.threads, P.pressure);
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
/// inverted a cell or had a non-finite residual.
bool line_search(const Problem& P, const NewtonOptions& o, double load, const VectorXd& du, VectorXd& u,
                 SystemState& s, double& eta, NewtonResult& res, std::string& reason, std::string& inverted) {
    const bool off = o.line_search == "off", slope = o.line_search == "slope";
    const double g0 = s.R.dot(du);
    double best_score = std::numeric_limits<double>::infinity(), best_eta = 0.0, trial_eta = 1.0;
    SystemState best, trial;
    for (int k = 0; k <= o.line_search_max; ++k, trial_eta *= 0.5) {
        std::string why;
        double ratio = std::numeric_limits<double>::quiet_NaN();
        if (assemble_at(P, o, u + trial_eta * du, load, trial, res, why)) {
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

Attempt newton_step(const Problem& P, LinearSolver& solver, const NewtonOptions& o, int step, double load,
                    const VectorXd& u0, NewtonResult& res) {
    Attempt a;
    a.u = u0;
    SystemState s;
    if (!assemble_at(P, o, a.u, load, s, res, a.reason)) return a;
    double prev = 0.0, last_du = 0.0, r0 = 0.0;
    int growth = 0;
    for (int it = 0;; ++it) {
        check_interrupt("Newton iteration");
        const double rn = s.R.lpNorm<Eigen::Infinity>();
        // SPEC.md §8 reference force. SPEC's F_ref has no activation term: with a ramped
        // activation the step is loaded by the active stress, so the predictor residual
        // (the unbalanced active force) joins the reference; otherwise a free contraction
        // would be "converged" at u^n (F_ref = 0) or never converge (F_ref ~ round-off).
        // The external force includes the follower pressure at the current iterate.
        if (it == 0) r0 = rn;
        double f_ref = std::max(s.f_ext.lpNorm<Eigen::Infinity>(), s.f_pen.lpNorm<Eigen::Infinity>());
        if (!P.model.activation.empty()) f_ref = std::max(f_ref, r0);
        NewtonRecord rec{step, load, it, rn, f_ref, 0.0, 0.0};
        a.iterations = it;
        if (!std::isfinite(rn)) {
            res.history.push_back(rec);
            a.reason = "numerical overflow: non-finite residual";
            return a;
        }
        if (f_ref == 0.0) {  // nothing loads the body: converged at u^n
            res.history.push_back(rec);
            a.converged = true;
            return a;
        }
        const double scale_u = std::max(a.u.lpNorm<Eigen::Infinity>(), o.spacing);
        if (rn <= o.tol_R * f_ref ||
            (it > 0 && last_du <= o.tol_u * scale_u && rn <= 100.0 * o.tol_R * f_ref)) {
            res.history.push_back(rec);
            a.converged = true;
            return a;
        }
        growth = (it > 0 && rn > prev) ? growth + 1 : 0;
        prev = rn;
        if (growth >= o.growth_limit) {
            res.history.push_back(rec);
            a.reason = "residual grew over " + std::to_string(o.growth_limit) + " iterations";
            return a;
        }
        if (it >= o.max_iterations) {
            res.history.push_back(rec);
            a.reason = "not converged in " + std::to_string(o.max_iterations) + " iterations";
            return a;
        }
        VectorXd du;
        try {
            solver.factorize(s.K);
            res.factorize_seconds += solver.info().factorize_seconds;
            if (solver.iterative()) solver.set_iterative_tolerance(forcing_term(o, f_ref, rn));
            du = solver.solve(-s.R);
            res.solve_seconds += solver.info().solve_seconds;
            res.linear_backend = solver.info().backend;
        } catch (const SolverError& e) {
            res.history.push_back(rec);
            a.reason = std::string("linear solve failed: ") + e.what();
            return a;
        }
        last_du = du.lpNorm<Eigen::Infinity>();
        rec.increment = last_du;
        if (!std::isfinite(last_du)) {
            res.history.push_back(rec);
            a.reason = "numerical overflow: the Newton increment is not finite (loads too large for double "
                       "precision, or a singular tangent)";
            return a;
        }
        double eta = 1.0;
        const bool ok = line_search(P, o, load, du, a.u, s, eta, res, a.reason, a.inverted);
        rec.step_factor = ok ? eta : 0.0;
        res.history.push_back(rec);
        if (!ok) return a;
        last_du *= eta;
    }
}
}  // namespace

NewtonResult solve_newton(const ScniModel& model, const MaterialAssignment& materials, const PenaltyBoundary& bc,
                          const VectorXd& f_ext, const std::vector<std::vector<std::int64_t>>& reaction_sets,
                          const NewtonOptions& o, const PressureLoad* pressure) {
    if (o.load_steps < 1) throw InputError("load_steps must be >= 1");
    if (o.max_iterations < 1) throw InputError("max_iterations must be >= 1");
    if (o.max_cutbacks < 0) throw InputError("max_cutbacks must be >= 0");
    if (!(o.tol_R > 0) || !(o.tol_u > 0)) throw InputError("tol_R and tol_u must be > 0");
    if (!(o.spacing > 0)) throw InputError("spacing must be > 0");
    if (o.line_search != "off" && o.line_search != "safeguard" && o.line_search != "slope")
        throw InputError("line_search must be 'off', 'safeguard' or 'slope'; got '" + o.line_search + "'");
    if (o.line_search_max < 0) throw InputError("line_search_max must be >= 0");
    if (!(o.line_search_slope > 0.0) || !std::isfinite(o.line_search_slope))
        throw InputError("line_search_slope must be finite and > 0");
    validate(model, materials);
    validate(bc, model.n_nodes());
    const Index n = 3 * model.n_nodes();
    if (f_ext.size() != 0 && f_ext.size() != n) throw InputError("f_ext must have 3 n_nodes entries");
    for (Index i = 0; i < f_ext.size(); ++i)
        if (!std::isfinite(f_ext[i])) throw InputError("external loads contain non-finite values");
    const bool follower = pressure && !pressure->empty();
    if (follower) validate(*pressure, model.n_nodes());
    if (follower && (o.linear_solver == "cholmod" || o.linear_solver == "ldlt"))
        throw InputError("a follower pressure makes the tangent non-symmetric; linear_solver '" + o.linear_solver +
                         "' needs a symmetric matrix: use 'auto', 'umfpack' or 'krylov'");
    check_rigid_body_modes(bc);  // before any factorization

    const TangentPattern pattern = system_pattern(model, bc, pressure);
    LinearSolverOptions lo = o.solver_options;
    // The pressure tangent is non-symmetric: skip the symmetry test and go to UMFPACK directly
    // (a nearly symmetric K with a tiny pressure part must not be sent to Cholesky).
    if (follower && o.linear_solver == "auto") lo.symmetry = "general";
    auto solver = make_linear_solver(o.linear_solver, lo);
    const Problem P{model, materials, bc, f_ext, pressure, pattern};
    NewtonResult res;
    res.u = VectorXd::Zero(n);
    auto record_step = [&](int iterations) {
        res.step_loads.push_back(res.load);
        res.step_iterations.push_back(iterations);
        if (o.store_states) res.states.push_back(res.u);
        for (const auto& set : reaction_sets) {
            const Vec3 r = penalty_reaction(bc, res.u, res.load, set);
            res.reactions.insert(res.reactions.end(), r.data(), r.data() + 3);
        }
    };
    int step = 1;
    try {
        for (; step <= o.load_steps; ++step) {
            const double target = static_cast<double>(step) / o.load_steps;
            double dt = target - res.load;
            int cuts = 0, iterations = 0;
            while (res.load < target - 1e-14) {
                const double t = std::min(target, res.load + dt);
                Attempt a = newton_step(P, *solver, o, step, t, res.u, res);
                iterations += a.iterations;
                if (a.converged) {
                    res.u = a.u;
                    res.load = (target - t < 1e-14) ? target : t;
                    continue;
                }
                if (cuts >= o.max_cutbacks) {
                    std::ostringstream msg;
                    msg << "Newton failed at load step " << step << " (load factor " << t << ") after " << cuts
                        << " step cut-backs: " << a.reason;
                    if (!a.inverted.empty() && a.reason.find("inverted") == std::string::npos)
                        msg << " (the line search backed off an " << a.inverted << ")";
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
