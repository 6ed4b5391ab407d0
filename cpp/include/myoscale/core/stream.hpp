// STREAM-like memory-bandwidth probe (copy and triad, McCalpin's kernels),
// used by the benchmarks as the bound a streaming stencil can reach.
#pragma once

#include "myoscale/core/types.hpp"

namespace myoscale {

struct StreamResult {
    double copy_gbs;   ///< best copy bandwidth, 16 bytes moved per element
    double triad_gbs;  ///< best triad bandwidth, 24 bytes moved per element
    Index n;           ///< elements per array
};

/// Allocate three arrays of n doubles, run `repeats` rounds of copy and triad
/// (single thread unless threads > 1 and OpenMP is available) and report the
/// best bandwidth of each in GB/s (1e9 bytes).
StreamResult stream_bandwidth(Index n, int repeats, int threads = 1);

}  // namespace myoscale
