// Test helper: a MechanicsProblem (mechanics/problem.hpp) from a test block's pieces.
#pragma once
#include <memory>
#include <string>
#include <vector>
#include "myoscale/mechanics/problem.hpp"

namespace myoscale::test {

/// Internal forces + penalty (reaction sets "set 0", "set 1", ...) + dead load f (if sized)
/// + follower pressure (if given and non-empty), in that order.
template <class Block>
std::unique_ptr<mechanics::MechanicsProblem> problem_of(const Block& b, const VectorXd& f = VectorXd(),
                                                        std::vector<std::vector<std::int64_t>> sets = {},
                                                        const mechanics::PressureLoad* pressure = nullptr) {
    auto p = std::make_unique<mechanics::MechanicsProblem>(b.model, b.materials);
    std::vector<std::string> names;
    for (std::size_t k = 0; k < sets.size(); ++k) names.push_back("set " + std::to_string(k));
    p->add_term(std::make_shared<mechanics::PenaltyTerm>(b.bc, names, sets));
    if (f.size()) p->add_term(std::make_shared<mechanics::DeadLoadTerm>(f));
    if (pressure && !pressure->empty()) p->add_term(std::make_shared<mechanics::FollowerPressureTerm>(*pressure));
    return p;
}

/// A point of the plain solve's ramp: λ = load, α = load x the model's activation.
struct RampPoint {
    std::vector<double> alpha;
    mechanics::LoadPoint at;
    RampPoint(const mechanics::MechanicsProblem& p, double load)
        : alpha(mechanics::scaled_activation(p.model(), load)), at{load, alpha.empty() ? nullptr : &alpha} {}
};

}  // namespace myoscale::test
