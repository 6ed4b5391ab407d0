// Parallel loops over contiguous blocks, with exceptions carried out of the
// OpenMP region (DESIGN.md core/: "parallel loops").
//
// Threads take contiguous index blocks in order, so results assembled block by
// block are the same for any thread count, and an error is never lost inside
// a parallel region: each block stops at its first exception, and the one of
// the lowest block -- hence of the lowest failing index -- is rethrown.
#pragma once

#include <algorithm>
#include <exception>
#include <vector>

#ifdef _OPENMP
#include <omp.h>
#endif

#include "myoscale/core/types.hpp"

namespace myoscale {

/// The most threads any loop of the package starts: the processors OpenMP
/// sees (or its default team size, if larger). Requests above it are capped
/// here, once, so that no loop asks libgomp for an absurd team (10^5 threads
/// crash it).
inline int max_threads() {
#ifdef _OPENMP
    return std::max(1, std::max(omp_get_num_procs(), omp_get_max_threads()));
#else
    return 1;
#endif
}

/// threads <= 0 means the OpenMP default; capped at max_threads(); 1 without OpenMP.
/// Every parallel region of the package takes its team size from here.
inline int resolve_threads(int threads) {
#ifdef _OPENMP
    return threads > 0 ? std::min(threads, max_threads()) : omp_get_max_threads();
#else
    (void)threads;
    return 1;
#endif
}

/// How many blocks parallel_blocks uses for n items: at most `threads`
/// (resolved), and no block smaller than min_block items (always >= 1).
inline int block_count(Index n, int threads, Index min_block) {
    const Index by_size = std::max<Index>(1, n / std::max<Index>(1, min_block));
    return static_cast<int>(std::max<Index>(1, std::min<Index>(resolve_threads(threads), by_size)));
}

/// Run body(block, begin, end) for the n_blocks contiguous blocks of [0, n),
/// one thread per block; rethrow the first (lowest) block's exception.
template <class Body>
void parallel_blocks(Index n, int n_blocks, Body&& body) {
    std::vector<std::exception_ptr> errors(n_blocks);
#pragma omp parallel for num_threads(n_blocks) schedule(static, 1)
    for (int t = 0; t < n_blocks; ++t) {
        try {
            body(t, n * t / n_blocks, n * (t + 1) / n_blocks);
        } catch (...) {
            errors[t] = std::current_exception();
        }
    }
    for (auto& e : errors)
        if (e) std::rethrow_exception(e);
}

}  // namespace myoscale
