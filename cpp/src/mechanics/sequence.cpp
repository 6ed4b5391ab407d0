// Quasi-static sequences; see sequence.hpp.
#include "myoscale/mechanics/sequence.hpp"

#include <chrono>
#include <cmath>
#include <limits>
#include <sstream>

#include "myoscale/core/errors.hpp"
#include "myoscale/core/interrupt.hpp"
#include "myoscale/core/memory.hpp"
#include "myoscale/core/parallel.hpp"
#include "myoscale/core/validate.hpp"
#include "myoscale/mechanics/newton_krylov.hpp"

// OpenBLAS's thread control, when the extension links OpenBLAS (weak: null with another BLAS)
extern "C" {
void openblas_set_num_threads(int) __attribute__((weak));
int openblas_get_num_threads(void) __attribute__((weak));
}

namespace myoscale::mechanics {

namespace {
/// SequenceOptions::blas_threads for the scope of a sequence (restored on every exit path).
struct BlasThreads {
    int before = 0;
    explicit BlasThreads(int want) {
        if (want <= 0 || !openblas_set_num_threads || !openblas_get_num_threads) return;
        before = openblas_get_num_threads();
        openblas_set_num_threads(resolve_threads(want));
    }
    ~BlasThreads() {
        if (before > 0) openblas_set_num_threads(before);
    }
    BlasThreads(const BlasThreads&) = delete;
    BlasThreads& operator=(const BlasThreads&) = delete;
};

void validate_times(const SequenceOptions& o) {
    if (o.times.empty()) throw InputError("output times: at least one is needed");
    for (std::size_t k = 0; k < o.times.size(); ++k) {
        if (!std::isfinite(o.times[k]))
            throw InputError("output time " + std::to_string(k) + " is " + format_number(o.times[k]) +
                             ": it must be finite");
        if (k > 0 && !(o.times[k] > o.times[k - 1]))
            throw InputError("output times must increase: time " + std::to_string(k) + " = " +
                             format_number(o.times[k]) + " ms follows " + format_number(o.times[k - 1]) + " ms");
    }
    if (!o.store.empty() && o.store.size() != o.times.size())
        throw InputError("store must have one flag per output time (" + std::to_string(o.times.size()) + ")");
    if (!std::isfinite(o.initial_load)) throw InputError("initial_load must be finite");
    if (o.blas_threads < 0) throw InputError("blas_threads must be >= 0, got " + std::to_string(o.blas_threads));
    if (o.checkpoint_every < 0)
        throw InputError("checkpoint_every must be >= 0, got " + std::to_string(o.checkpoint_every));
}

/// The K+ factor of the uninterrupted run, made again at the checkpoint's factor state.
void remake_factor(const MechanicsProblem& problem, const SequenceCheckpoint& c, const NewtonOptions& no,
                   ProjectedFactor& factor) {
    if (c.factor_u.size() != 3 * problem.n_nodes() || !c.factor_u.allFinite() || !std::isfinite(c.factor_load))
        throw InputError("the checkpoint's factor state has the wrong size or non-finite values");
    if (!std::isfinite(c.factor_rate) || c.factor_rate < 0.0 || !std::isfinite(c.factor_excess) || c.factor_excess < 0.0)
        throw InputError("the checkpoint's factor_rate and factor_excess must be finite and >= 0");
    if (!c.factor_alpha.empty() && static_cast<Index>(c.factor_alpha.size()) != problem.n_cells())
        throw InputError("the checkpoint's factor activation must have one entry per cell");
    for (double a : c.factor_alpha)
        if (!std::isfinite(a)) throw InputError("the checkpoint's factor activation has non-finite values");
    SystemState s;
    s.projected = true;
    problem.assemble(c.factor_u, LoadPoint{c.factor_load, c.factor_alpha.empty() ? nullptr : &c.factor_alpha},
                     true, s, no.threads);
    factor.refactor(s.K_spd);
    factor.made_u = c.factor_u;
    factor.made_load = c.factor_load;
    factor.made_alpha = c.factor_alpha;
    factor.stale = c.factor_stale;
    factor.direct = c.factor_direct;
    factor.fresh_rate = c.factor_rate;
    factor.excess_iterations = c.factor_excess;
}
/// A refactorization forced at output index k (sequence_refactor_every > 0; 0: the policy only).
bool refactor_due(const NewtonOptions& no, Index k) {
    return no.sequence_refactor_every > 0 && k % no.sequence_refactor_every == 0;
}

/// The Lagrange quadratic through the last three output states (u at c.time, previous_u, previous2_u),
/// evaluated at t.
VectorXd quadratic_extrapolation(const SequenceCheckpoint& c, double t) {
    const double t1 = c.time, t2 = c.previous_time, t3 = c.previous2_time;
    const double l1 = (t - t2) * (t - t3) / ((t1 - t2) * (t1 - t3));
    const double l2 = (t - t1) * (t - t3) / ((t2 - t1) * (t2 - t3));
    const double l3 = (t - t1) * (t - t2) / ((t3 - t1) * (t3 - t2));
    return l1 * c.u + l2 * c.previous_u + l3 * c.previous2_u;
}

/// |R|_inf at u at the end of the path (λ1, α1), the residual only (s: that state, Newton's start
/// state when u is where it starts: LoadPath::start); infinity when u inverts a cell or overflows
/// (then it is no predictor). Polls for Ctrl-C first (the residual assembly does not).
double end_residual(const MechanicsProblem& problem, const LoadPath& path, const VectorXd& u, int threads,
                    SystemState& s) {
    check_interrupt("the sequence predictor's residual check");
    const std::vector<double> alpha = path.alpha_at(1.0);
    try {
        problem.assemble(u, LoadPoint{path.load_at(1.0), alpha.empty() ? nullptr : &alpha}, false, s, threads);
    } catch (const InvertedConfigurationError&) {
        return std::numeric_limits<double>::infinity();
    } catch (const NumericalError&) {
        return std::numeric_limits<double>::infinity();
    }
    return s.R.lpNorm<Eigen::Infinity>();
}
}  // namespace

SequenceResult solve_sequence(const MechanicsProblem& problem, const ActivationFn& activation,
                              const SequenceOptions& o, const VectorXd& initial_u,
                              const std::vector<double>& initial_activation, const SequenceCheckpoint* resume) {
    validate_times(o);
    validate(o.newton);
    const Index n = 3 * problem.n_nodes();
    const Index T = static_cast<Index>(o.times.size());
    SequenceCheckpoint state;
    state.fingerprint = problem.fingerprint();
    if (resume) {
        if (resume->fingerprint != state.fingerprint)
            throw InputError("the checkpoint belongs to another problem (its fingerprint differs: other nodes, "
                             "cells, materials' labels, boundary conditions or loads)");
        if (resume->next < 0 || resume->next > T)
            throw InputError("the checkpoint's next output index " + std::to_string(resume->next) +
                             " is outside the " + std::to_string(T) + " output times");
        if (resume->next > 0 && o.times[resume->next - 1] != resume->time)
            throw InputError("the checkpoint was taken at t = " + format_number(resume->time) +
                             " ms, but output time " + std::to_string(resume->next - 1) + " is " +
                             format_number(o.times[resume->next - 1]) + " ms: pass the same output times");
        if (resume->u.size() != n || !resume->u.allFinite())
            throw InputError("the checkpoint's state has the wrong size or non-finite values");
        if (resume->previous_u.size() &&
            (resume->previous_u.size() != n || !resume->previous_u.allFinite() ||
             !std::isfinite(resume->previous_time) || resume->next < 2 ||
             !(resume->previous_time < resume->time)))
            throw InputError("the checkpoint's previous state has the wrong size, non-finite values or a time "
                             "not before the checkpoint's");
        if (resume->previous2_u.size() &&
            (resume->previous_u.size() != n || resume->previous2_u.size() != n || !resume->previous2_u.allFinite() ||
             !std::isfinite(resume->previous2_time) || resume->next < 3 ||
             !(resume->previous2_time < resume->previous_time)))
            throw InputError("the checkpoint's second previous state (previous2_u) needs the previous state, and "
                             "must have its size, finite values and a time before the previous state's");
        state = *resume;
        if (!state.activation.empty()) problem.cell_activation(state.activation, "the checkpoint's activation");
    } else {
        if (initial_u.size() != 0 && initial_u.size() != n)
            throw InputError("the initial state must have shape (n_nodes, 3) = (" + std::to_string(n / 3) +
                             ", 3), got " + std::to_string(initial_u.size()) + " values");
        if (!initial_u.allFinite()) throw InputError("the initial state contains non-finite values");
        state.u = initial_u.size() ? initial_u : VectorXd::Zero(n);
        state.load = o.initial_load;
        if (!initial_activation.empty()) problem.cell_activation(initial_activation, "the initial activation");
        state.activation = initial_activation;
    }
    Index stored = 0;
    for (Index k = state.next; k < T; ++k) stored += !o.store.empty() && o.store[k];
    require_memory("stored sequence states", 8.0 * static_cast<double>(n) * static_cast<double>(stored));

    SequenceResult res;
    res.first = state.next;
    res.reaction_names = problem.reaction_names();
    NewtonOptions no = o.newton;
    no.load_steps = 1;
    no.store_states = false;
    no.progress = nullptr;
    problem.check_rigid_body_modes();
    const BlasThreads blas(o.blas_threads);
    auto solver = make_newton_solver(problem, no);
    std::unique_ptr<ProjectedFactor> factor;  // kept across output times (newton.hpp, issue 15)
    if (resolved_method(problem, no) != "direct") factor = std::make_unique<ProjectedFactor>(no.solver_options);
    if (factor && resume && resume->factor_u.size() && state.next < T &&
        !refactor_due(no, state.next))
        remake_factor(problem, *resume, no, *factor);
    using Clock = std::chrono::steady_clock;
    for (Index k = state.next; k < T; ++k) {
        const auto t0 = Clock::now();
        std::vector<double> a_new;
        LoadPath path;
        try {
            a_new = activation(k, o.times[k]);
            path.load0 = state.load;
            path.load1 = 1.0;
            if (!a_new.empty()) {
                path.alpha1 =
                    problem.cell_activation(a_new, "activation at t = " + format_number(o.times[k]) + " ms");
                path.alpha0 = state.activation.empty() ? std::vector<double>(path.alpha1.size(), 0.0)
                                                       : problem.cell_activation(state.activation, "activation");
            } else if (!state.activation.empty()) {
                path.alpha0 = problem.cell_activation(state.activation, "activation");
                path.alpha1.assign(path.alpha0.size(), 0.0);
            }
        } catch (const Interrupted&) {
            res.interrupted = true;
            clear_interrupt();
            res.message = "interrupted before output time " + std::to_string(k);
            break;
        } catch (const InputError& e) {  // a bad activation field: stop with what is complete
            res.input_error = true;
            res.message = e.what();
            break;
        }
        if (factor && refactor_due(no, k)) factor->stale = true;
        // the predictor (sequence.hpp): extrapolate from the last two output states when it helps
        VectorXd u0 = state.u;
        bool extrapolated = false;
        const auto t_pred = Clock::now();
        SystemState at_last, at_pred;  // residual-only states: Newton starts from the chosen one
        bool last_ok = false;
        if (state.previous_u.size() == n && k >= 2) {
            const double w = (o.times[k] - state.time) / (state.time - state.previous_time);
            try {
                const double r_last = end_residual(problem, path, state.u, no.threads, at_last);
                last_ok = std::isfinite(r_last);
                if (last_ok) path.start = &at_last;
                double best = r_last;
                const auto consider = [&](VectorXd candidate) {  // Newton starts there if its residual is smallest
                    SystemState at;
                    if (!candidate.allFinite()) return;
                    const double r = end_residual(problem, path, candidate, no.threads, at);
                    if (!(r < best)) return;
                    best = r;
                    u0 = std::move(candidate);
                    at_pred = std::move(at);
                    path.predictor_residual = r_last;
                    path.start = &at_pred;
                    extrapolated = true;
                };
                consider(state.u + w * (state.u - state.previous_u));  // linear
                if (state.previous2_u.size() == n && k >= 3) consider(quadratic_extrapolation(state, o.times[k]));
            } catch (const Interrupted&) {  // Ctrl-C in the residual checks: stop at output k - 1
                res.interrupted = true;
                clear_interrupt();
                res.message = "interrupted in the predictor's residual checks before output time " + std::to_string(k);
                break;
            }
        }
        const double predictor_seconds = std::chrono::duration<double>(Clock::now() - t_pred).count();
        NewtonResult r = solve_newton(problem, path, no, u0, solver.get(), factor.get());
        if (extrapolated && !r.converged && !r.interrupted) {  // once more from the last converged state
            path.predictor_residual = 0.0;
            path.start = last_ok ? &at_last : nullptr;
            NewtonResult again = solve_newton(problem, path, no, state.u, solver.get(), factor.get());
            again.history.insert(again.history.begin(), r.history.begin(), r.history.end());
            again.cutbacks += r.cutbacks;
            again.refactorizations += r.refactorizations;
            again.krylov_iterations += r.krylov_iterations;
            again.direct_fallbacks += r.direct_fallbacks;
            again.assembly_seconds += r.assembly_seconds;
            again.factorize_seconds += r.factorize_seconds;
            again.solve_seconds += r.solve_seconds;
            r = std::move(again);
        }
        for (auto rec : r.history) {
            rec.step = static_cast<int>(k) + 1;
            res.history.push_back(rec);
        }
        if (!r.linear_backend.empty()) res.linear_backend = r.linear_backend;
        if (r.interrupted) {
            res.interrupted = true;
            res.message = "interrupted at output time " + std::to_string(k) + " (t = " + format_number(o.times[k]) +
                          " ms)";
            break;
        }
        if (!r.converged) {
            std::ostringstream msg;
            msg << "output time " << k << " (t = " << o.times[k] << " ms): " << r.message;
            res.message = msg.str();
            break;
        }
        state.previous2_u = std::move(state.previous_u);
        state.previous2_time = state.previous_time;
        state.previous_u = std::move(state.u);
        state.previous_time = state.time;
        if (k == 0) state.previous_u = VectorXd();  // the initial state is no output state
        state.u = r.u;
        state.load = 1.0;
        state.activation = a_new;
        state.next = k + 1;
        state.time = o.times[k];
        if (factor && factor->valid) {
            state.factor_u = factor->made_u;
            state.factor_load = factor->made_load;
            state.factor_alpha = factor->made_alpha;
            state.factor_stale = factor->stale;
            state.factor_direct = factor->direct;
            state.factor_rate = factor->fresh_rate;
            state.factor_excess = factor->excess_iterations;
        } else {
            state.factor_u = VectorXd();
            state.factor_alpha.clear();
            state.factor_direct = false;
            state.factor_rate = state.factor_excess = 0.0;
        }
        res.times.push_back(o.times[k]);
        res.reactions.insert(res.reactions.end(), r.reactions.begin(), r.reactions.end());
        if (!o.store.empty() && o.store[k]) {
            res.state_index.push_back(k);
            res.states.push_back(state.u);
        }
        res.iterations.push_back(r.step_iterations.empty() ? 0 : r.step_iterations.back());
        res.cutbacks.push_back(r.cutbacks);
        res.refactorizations.push_back(r.refactorizations);
        res.krylov_iterations.push_back(r.krylov_iterations);
        res.direct_fallbacks.push_back(r.direct_fallbacks);
        res.seconds.push_back(std::chrono::duration<double>(Clock::now() - t0).count());
        res.assembly_seconds.push_back(r.assembly_seconds + predictor_seconds);
        res.factorize_seconds.push_back(r.factorize_seconds);
        res.solve_seconds.push_back(r.solve_seconds);
        if (o.on_checkpoint && o.checkpoint_every > 0 && (k + 1) % o.checkpoint_every == 0 && k + 1 < T) {
            res.checkpoint = state;  // the resume point; the run goes on with its factor (sequence.hpp)
            if (!o.on_checkpoint(res)) {
                res.message = "stopped by the checkpoint callback after output time " + std::to_string(k);
                break;
            }
        }
        if (o.progress && !o.progress(static_cast<long>(k + 1), static_cast<long>(T))) {
            res.message = "stopped by the progress callback after output time " + std::to_string(k);
            break;
        }
    }
    res.checkpoint = state;
    res.completed = state.next == T;
    if (res.completed) res.message = "completed";
    return res;
}

}  // namespace myoscale::mechanics
