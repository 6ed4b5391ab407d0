#include "myoscale/core/stream.hpp"

#include <algorithm>
#include <chrono>
#include <vector>

#include "myoscale/core/validate.hpp"

#ifdef MYOSCALE_HAVE_OPENMP
#include <omp.h>
#endif

namespace myoscale {

namespace {
double seconds_since(std::chrono::steady_clock::time_point t0) {
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}
}  // namespace

StreamResult stream_bandwidth(Index n, int repeats, int threads) {
    require_at_least("n", n, 1000);
    require_at_least("repeats", repeats, 1);
    require_at_least("threads", threads, 1);
    std::vector<double> a(n, 1.0), b(n, 2.0), c(n, 0.0);
    double best_copy = 1e300, best_triad = 1e300;
    const double s = 3.0;
    for (int r = 0; r < repeats; ++r) {
        auto t0 = std::chrono::steady_clock::now();
#pragma omp parallel for num_threads(threads) schedule(static) if (threads > 1)
        for (Index i = 0; i < n; ++i) c[i] = a[i];
        best_copy = std::min(best_copy, seconds_since(t0));
        t0 = std::chrono::steady_clock::now();
#pragma omp parallel for num_threads(threads) schedule(static) if (threads > 1)
        for (Index i = 0; i < n; ++i) a[i] = b[i] + s * c[i];
        best_triad = std::min(best_triad, seconds_since(t0));
    }
    // Keep the compiler from discarding the loops.
    volatile double sink = a[n / 2] + c[n / 3];
    (void)sink;
    return {16.0 * n / best_copy / 1e9, 24.0 * n / best_triad / 1e9, n};
}

}  // namespace myoscale
