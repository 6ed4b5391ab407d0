// One package-wide memory budget (issue #10 item 7): every allocation that
// scales with a user-given size (nodes, steps, records, points) is estimated
// first and refused above the budget with a message that quotes both, instead
// of a bare std::bad_alloc / MemoryError (or an 8 GB array returned).
#pragma once

#include <string>

namespace myoscale {

/// The memory available to the process now (MemAvailable of /proc/meminfo;
/// physical pages from sysconf elsewhere), in bytes.
double available_memory_bytes();

/// The budget in bytes: set_memory_budget's value, or the available memory.
double memory_budget_bytes();

/// Set the budget (bytes > 0), or back to "the available memory" with 0.
void set_memory_budget_bytes(double bytes);

/// "12.3 GB" style text (powers of 1000).
std::string format_bytes(double bytes);

/// Throw MemoryBudgetError "<what> needs <bytes>, above the memory budget of
/// <budget> (...)" if bytes exceeds the budget (or is not finite).
void require_memory(const std::string& what, double bytes);

}  // namespace myoscale
