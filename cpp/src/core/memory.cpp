// Package-wide memory budget (core/memory.hpp).
#include "myoscale/core/memory.hpp"

#include <unistd.h>

#include <atomic>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <sstream>

#include "myoscale/core/errors.hpp"

namespace myoscale {

namespace {
std::atomic<double> g_budget{0.0};  // 0: the available memory
}

double available_memory_bytes() {
    std::ifstream in("/proc/meminfo");
    std::string key;
    double kb = 0.0;
    std::string unit;
    while (in >> key >> kb >> unit)
        if (key == "MemAvailable:") return kb * 1024.0;
    const long pages = sysconf(_SC_AVPHYS_PAGES), size = sysconf(_SC_PAGE_SIZE);
    if (pages > 0 && size > 0) return static_cast<double>(pages) * static_cast<double>(size);
    return 8.0e9;  // nothing known: a conservative guess
}

double memory_budget_bytes() {
    const double b = g_budget.load();
    return b > 0.0 ? b : available_memory_bytes();
}

void set_memory_budget_bytes(double bytes) {
    if (!(std::isfinite(bytes) && bytes >= 0.0))
        throw InputError("memory budget must be finite and >= 0 bytes (0: the available memory), got " +
                         std::to_string(bytes));
    g_budget.store(bytes);
}

std::string format_bytes(double bytes) {
    const char* units[] = {"B", "kB", "MB", "GB", "TB", "PB", "EB"};
    int u = 0;
    double v = bytes;
    while (std::fabs(v) >= 1000.0 && u < 6) {
        v /= 1000.0;
        ++u;
    }
    char buf[64];
    if (!std::isfinite(bytes)) return "an unbounded amount";
    std::snprintf(buf, sizeof buf, u == 0 ? "%.0f %s" : "%.3g %s", v, units[u]);
    return buf;
}

void require_memory(const std::string& what, double bytes) {
    const double budget = memory_budget_bytes();
    if (std::isfinite(bytes) && bytes <= budget) return;
    const bool set = g_budget.load() > 0.0;
    throw MemoryBudgetError(what + " needs " + format_bytes(bytes) + ", above the memory budget of " +
                            format_bytes(budget) +
                            (set ? " (set by myoscale.set_memory_budget)"
                                 : " (the available memory; myoscale.set_memory_budget changes it)") +
                            "; use a smaller size");
}

}  // namespace myoscale
