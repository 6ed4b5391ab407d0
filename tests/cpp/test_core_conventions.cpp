// core/: parameter tables, the step-count rule, the thread cap, the memory
// budget and interrupt polling (issues #10, #11).
#include <catch2/catch.hpp>

#include <cmath>
#include <string>

#include "myoscale/core/errors.hpp"
#include "myoscale/core/interrupt.hpp"
#include "myoscale/core/memory.hpp"
#include "myoscale/core/parallel.hpp"
#include "myoscale/core/parameters.hpp"
#include "myoscale/core/steps.hpp"
#include "myoscale/excitation/fitzhugh_nagumo.hpp"

using namespace myoscale;

namespace {
struct Toy {
    double k = 2.0;
    double rate = 0.5;
};

const StructTable<Toy>& toy_table() {
    static const StructTable<Toy> t = [] {
        StructTable<Toy> s("toy", "a test model", "tests");
        s.add(&Toy::k, "k", "N/cm^2", "stiffness", "tests", greater_than(0.0))
            .add(&Toy::rate, "rate", "1/ms", "rate", "tests", closed(0.0, 1.0))
            .with_set("stiff", "a stiff toy", "tests", {{"k", 100.0}});
        return s;
    }();
    return t;
}

std::string message_of(const std::function<void()>& f) {
    try {
        f();
    } catch (const InputError& e) {
        return e.what();
    }
    return "";
}
}  // namespace

TEST_CASE("parameter table: defaults from the struct, named sets, one message format", "[core][parameters]") {
    const auto& t = toy_table();
    CHECK(t.find("k").default_value == 2.0);
    CHECK(t.from_set("stiff").k == 100.0);
    CHECK(t.from_set("stiff").rate == 0.5);
    CHECK(message_of([&] { t.from_values({{"k", -1.0}}); }) == "toy.k = -1 N/cm^2 is outside (0, inf)");
    CHECK(message_of([&] { t.from_values({{"rate", 2.0}}); }) == "toy.rate = 2 1/ms is outside [0, 1]");
    CHECK(message_of([&] { t.from_values({{"kk", 1.0}}); }).find("unknown parameter 'kk' of toy") == 0);
    CHECK(message_of([&] { t.from_values({{"k", NAN}}); }).find("toy.k = nan") == 0);
    Toy bad;
    bad.rate = -0.1;
    CHECK_THROWS_AS(t.validate(bad), InputError);
    CHECK_THROWS_AS(t.set("nope"), InputError);
}

TEST_CASE("parameter table: a default outside its range and a bad named set are refused", "[core][parameters]") {
    StructTable<Toy> t("toy2", "", "");
    CHECK_THROWS_AS(t.add(&Toy::k, "k", "1", "", "", greater_than(5.0)), InputError);
    t.add(&Toy::rate, "rate", "1", "", "", closed(0.0, 1.0));
    CHECK_THROWS_AS(t.with_set("bad", "", "", {{"rate", 3.0}}), InputError);
    CHECK_THROWS_AS(t.add(&Toy::rate, "rate", "1", "", ""), InputError);  // declared twice
}

TEST_CASE("parameter table: FHN's sets are its table's (SPEC.md §1.3)", "[core][parameters]") {
    const auto p = excitation::fhn_parameter_set("S3");
    CHECK(p.c1 == 10.0);
    CHECK(p.c5 == 1.25);
    CHECK(p.a == 0.7);
    excitation::FhnParameters q;
    q.c5 = 0.0;
    CHECK(message_of([&] { excitation::validate(q); }) == "fhn.c5 = 0 time is outside (0, inf)");
}

TEST_CASE("step_count: SPEC §0's round(T/dt), half away from zero, and its refusals", "[core][steps]") {
    CHECK(step_count(30.0, 0.02) == 1500);
    CHECK(step_count(0.25, 0.1) == 3);  // 2.5 -> 3 (half away from zero; Python's round gives 2)
    CHECK(step_count(0.0, 0.1) == 0);
    CHECK_THROWS_AS(step_count(1.0, 0.0), InputError);
    CHECK_THROWS_AS(step_count(-1.0, 0.1), InputError);
    CHECK_THROWS_AS(step_count(1e300, 1e-3), InputError);
    CHECK_THROWS_AS(step_count(NAN, 1e-3), InputError);
}

TEST_CASE("thread counts are capped once, in core/parallel.hpp", "[core][parallel]") {
    CHECK(resolve_threads(100000) <= max_threads());
    CHECK(resolve_threads(1) == 1);
    CHECK(block_count(1000000, 100000, 1) <= max_threads());
}

TEST_CASE("memory budget: estimates above it are refused with both sizes quoted", "[core][memory]") {
    CHECK(available_memory_bytes() > 0.0);
    set_memory_budget_bytes(1e6);
    try {
        require_memory("a test array", 2e9);
        FAIL("no error");
    } catch (const MemoryBudgetError& e) {
        const std::string m = e.what();
        CHECK(m.find("a test array needs 2 GB") != std::string::npos);
        CHECK(m.find("1 MB") != std::string::npos);
    }
    CHECK_NOTHROW(require_memory("a small array", 1e5));
    CHECK_THROWS_AS(require_memory("an unbounded array", INFINITY), MemoryBudgetError);
    set_memory_budget_bytes(0.0);
    CHECK(memory_budget_bytes() == available_memory_bytes());
    CHECK_THROWS_AS(set_memory_budget_bytes(-1.0), InputError);
}

TEST_CASE("interrupt flag: sticky until cleared; check_interrupt throws Interrupted", "[core][interrupt]") {
    clear_interrupt();
    CHECK_FALSE(interrupt_requested());
    CHECK_NOTHROW(check_interrupt("a loop"));
    request_interrupt();
    CHECK(interrupt_requested());
    CHECK(interrupt_requested());
    CHECK_THROWS_AS(check_interrupt("a loop"), Interrupted);
    clear_interrupt();
    CHECK_FALSE(interrupt_requested());
}
