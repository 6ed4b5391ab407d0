// Newton-Raphson with load stepping for the penalty-regularised total-Lagrangian
// problem (SPEC.md §8, eq 5.19):
//
//   K^ν Δu = −R^ν,  R = R_int(u) − t f_ext + R_pen(u; t g),  t = load factor
//
// The prescribed g, the dead loads f_ext and the activation α ramp linearly
// over load_steps steps. Convergence (max-norms, §8): F_ref = max(|t f_ext|,
// |f_pen|); converged when |R| <= tol_R F_ref, or |Δu| <= tol_u max(|u|, s)
// and |R| <= 100 tol_R F_ref; F_ref = 0 is converged at u^n. Extension: when
// the activation ramps (model.activation given), F_ref also includes the
// predictor residual |R^0| of the step (the unbalanced active force). A step that does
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
// without line search). The full step is assembled with its tangent, so an
// accepted η = 1 costs nothing extra.
//
// Follower pressure (pressure.hpp) enters R and K; its tangent is not
// symmetric, so "auto" is told the matrix is general (UMFPACK) when the
// problem has pressure points.
#pragma once
#include <cstdint>
#include <string>
#include <vector>
#include "myoscale/core/progress.hpp"
#include "myoscale/mechanics/assembly.hpp"
#include "myoscale/mechanics/boundary.hpp"
#include "myoscale/mechanics/linear_solvers.hpp"
#include "myoscale/mechanics/pressure.hpp"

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
};

/// One Newton iteration, for the history.
struct NewtonRecord {
    int step = 0;            ///< load step (1-based)
    double load = 0.0;       ///< load factor tried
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
    double load = 0.0;                    ///< its load factor
    std::vector<double> step_loads;       ///< load factor of each converged load step
    std::vector<int> step_iterations;     ///< Newton iterations of each (summed over substeps)
    std::vector<VectorXd> states;         ///< u of each converged load step (store_states)
    std::vector<double> reactions;        ///< steps x sets x 3
    std::vector<NewtonRecord> history;
    int cutbacks = 0;
    std::string linear_backend;
    double assembly_seconds = 0.0, factorize_seconds = 0.0, solve_seconds = 0.0;
};

/// Residual R (and tangent K if wanted) and penalty force at (u, t).
struct SystemState {
    VectorXd R, f_pen;
    VectorXd f_ext;      ///< external force at (u, t): t f_ext + follower pressure force
    SparseMatrixCSC K;
    double energy = 0.0;
};
void assemble_system(const ScniModel& model, const MaterialAssignment& materials, const PenaltyBoundary& bc,
                     const VectorXd& f_ext, const TangentPattern& pattern, const VectorXd& u, double load,
                     bool tangent, SystemState& out, int threads = 0, const PressureLoad* pressure = nullptr);

/// Pattern of the full system (cells, penalty points and pressure points).
TangentPattern system_pattern(const ScniModel& model, const PenaltyBoundary& bc,
                              const PressureLoad* pressure = nullptr);

NewtonResult solve_newton(const ScniModel& model, const MaterialAssignment& materials, const PenaltyBoundary& bc,
                          const VectorXd& f_ext, const std::vector<std::vector<std::int64_t>>& reaction_sets,
                          const NewtonOptions& options, const PressureLoad* pressure = nullptr);

}  // namespace myoscale::mechanics
