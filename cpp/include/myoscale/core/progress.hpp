// Progress reporting for long runs. The core calls the callback every few
// hundred steps (never per node); returning false asks the run to stop early
// and return what it has so far.
#pragma once

#include <functional>

namespace myoscale {

/// done, total -> keep going?
using ProgressFn = std::function<bool(long done, long total)>;

}  // namespace myoscale
