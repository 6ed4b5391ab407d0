// Row-by-row parallel construction of CSR matrices (the format every sparse
// meshfree operator crosses the C++/Python boundary in: indptr, indices and
// `width` values per stored entry, e.g. Psi and its gradient, or the dim
// components of a smoothed gradient).
#pragma once

#include <algorithm>
#include <cstdint>
#include <cstdlib>
#include <exception>
#include <limits>
#include <new>
#include <utility>
#include <vector>

#if defined(__linux__)
#include <sys/mman.h>
#endif

#ifdef _OPENMP
#include <omp.h>
#endif

#include "myoscale/core/interrupt.hpp"
#include "myoscale/core/parallel.hpp"
#include "myoscale/core/types.hpp"

namespace myoscale::meshfree {

struct CsrRows {
    Index n_rows = 0;
    Index n_cols = 0;
    int width = 1;                       ///< values per stored entry
    std::vector<std::int64_t> indptr;    ///< n_rows + 1
    std::vector<std::int64_t> indices;   ///< nnz, sorted within each row
    std::vector<double> values;          ///< nnz x width, row-major
    Index nnz() const { return static_cast<Index>(indices.size()); }
};

/// Append-only buffer one thread fills with its rows.
struct RowSink {
    int width = 1;
    std::vector<std::int64_t> indices;
    std::vector<double> values;
    std::vector<std::int64_t> counts;  ///< entries per row, in row order
    void push(std::int64_t col, const double* v) {
        indices.push_back(col);
        values.insert(values.end(), v, v + width);
    }
};

/// Room for a block of `rows` after its first 64 rows: twice their mean row length. Rows run
/// in a spatial (Z-curve) order, so the first ones sit at a corner of the domain, where fewer
/// nodes cover a point (10^5 scattered nodes: 0.76 of the mean), and an under-estimate costs
/// a doubling copy into fresh pages (on the first call in a process each fresh page is also
/// a fault the kernel zeroes: that copy was ~1/4 of the call). Reserving only takes address
/// space: pages never written are never backed, so over-reserving costs nothing.
inline std::size_t reserve_estimate(std::size_t first_64_entries, Index rows) {
    return static_cast<std::size_t>(static_cast<double>(first_64_entries) / 64.0 * static_cast<double>(rows) * 2.0);
}

inline void reserve_for(RowSink& sink, Index rows) {
    const auto want = reserve_estimate(sink.indices.size(), rows);
    if (want > sink.indices.capacity()) {
        sink.indices.reserve(want);
        sink.values.reserve(want * static_cast<std::size_t>(sink.width));
    }
}

/// Rows r0..r1-1 of one block into sink (RowSink or KeySink: indices, counts): poll for an
/// interrupt every 64 rows (return at the request), reserve() after the first 64 rows.
template <class Sink, class Worker, class Reserve>
void fill_rows(Sink& sink, Index r0, Index r1, Worker&& worker, Reserve&& reserve) {
    sink.counts.reserve(r1 - r0);
    for (Index r = r0; r < r1; ++r) {
        if ((r - r0) % 64 == 0 && interrupt_requested()) return;
        if (r - r0 == 64) reserve();
        const std::size_t before = sink.indices.size();
        worker(r, sink);
        sink.counts.push_back(static_cast<std::int64_t>(sink.indices.size() - before));
    }
}

/// Build a CSR matrix row by row. make_worker() is called once per thread and
/// returns a callable worker(row, sink) that appends the row's entries (sorted
/// by column) to sink. Threads take contiguous row blocks, so the result is
/// the same for any thread count. An exception in any row is rethrown (the
/// one of the lowest row), never lost in a parallel region. Every block polls
/// for an interrupt (core/interrupt.hpp) every 64 rows; after a request all
/// blocks stop and Interrupted("interrupted during <what>") is thrown.
template <class MakeWorker>
CsrRows build_csr_rows(Index n_rows, Index n_cols, int width, int threads, MakeWorker&& make_worker,
                       const char* what = "sparse row construction") {
    const int T = block_count(n_rows, threads, 64);
    std::vector<RowSink> sinks(T);
    parallel_blocks(n_rows, T, [&](int t, Index r0, Index r1) {
        RowSink& sink = sinks[t];
        sink.width = width;
        fill_rows(sink, r0, r1, make_worker(), [&] { reserve_for(sink, r1 - r0); });
    });
    check_interrupt(what);
    CsrRows out;
    out.n_rows = n_rows;
    out.n_cols = n_cols;
    out.width = width;
    out.indptr.assign(n_rows + 1, 0);
    Index r = 0;
    std::size_t nnz = 0;
    for (const auto& s : sinks) {
        for (auto c : s.counts) { out.indptr[r + 1] = out.indptr[r] + c; ++r; }
        nnz += s.indices.size();
    }
    if (T == 1) {  // one block: hand its buffers over without copying
        out.indices = std::move(sinks[0].indices);
        out.values = std::move(sinks[0].values);
        return out;
    }
    out.indices.reserve(nnz);
    out.values.reserve(nnz * width);
    for (auto& s : sinks) {
        out.indices.insert(out.indices.end(), s.indices.begin(), s.indices.end());
        out.values.insert(out.values.end(), s.values.begin(), s.values.end());
        std::vector<std::int64_t>().swap(s.indices);
        std::vector<double>().swap(s.values);
    }
    return out;
}

/// The rows of `p` put back in place: row r of `p` becomes row order[r] of the result
/// (for rows computed in a spatial order, e.g. NodeGrid::morton_order).
inline CsrRows unpermute_rows(CsrRows p, const std::vector<Index>& order) {
    CsrRows out;
    out.n_rows = p.n_rows;
    out.n_cols = p.n_cols;
    out.width = p.width;
    out.indptr.assign(p.n_rows + 1, 0);
    for (Index r = 0; r < p.n_rows; ++r) out.indptr[order[r] + 1] = p.indptr[r + 1] - p.indptr[r];
    for (Index L = 0; L < p.n_rows; ++L) out.indptr[L + 1] += out.indptr[L];
    out.indices.resize(p.indices.size());
    out.values.resize(p.values.size());
    const int w = p.width;
    for (Index r = 0; r < p.n_rows; ++r) {
        const auto a = p.indptr[r], b = p.indptr[r + 1], to = out.indptr[order[r]];
        std::copy(p.indices.begin() + a, p.indices.begin() + b, out.indices.begin() + to);
        std::copy(p.values.begin() + a * w, p.values.begin() + b * w, out.values.begin() + to * w);
    }
    return out;
}

/// Allocator of the large result buffers: resize() leaves new entries uninitialised (each
/// is written once afterwards; zero-filling first was a second pass over ~36 B per pair),
/// and a buffer of >= 4 MiB is aligned to 2 MiB and offered transparent huge pages
/// (Linux madvise; one page fault per 2 MiB instead of per 4 KiB where the kernel agrees,
/// else ordinary pages). Memory comes from malloc/aligned_alloc and goes back with free.
template <class T>
struct BufferAllocator {
    using value_type = T;
    static constexpr std::size_t kHugePage = std::size_t{2} << 20;
    BufferAllocator() = default;
    template <class U>
    BufferAllocator(const BufferAllocator<U>&) noexcept {}
    T* allocate(std::size_t n) {
        if (n > std::numeric_limits<std::size_t>::max() / sizeof(T)) throw std::bad_alloc();
        const std::size_t bytes = n * sizeof(T);
        void* p = nullptr;
        if (bytes >= 2 * kHugePage) {
            const std::size_t rounded = (bytes + kHugePage - 1) / kHugePage * kHugePage;
            p = std::aligned_alloc(kHugePage, rounded);
#if defined(__linux__) && defined(MADV_HUGEPAGE)
            static const bool no_huge = std::getenv("MYOSCALE_NO_HUGEPAGES") != nullptr;  // diagnostic switch (read once): A/B the advice
            if (p && !no_huge) madvise(p, rounded, MADV_HUGEPAGE);  // advice only: failure changes nothing
#endif
        } else {
            p = std::malloc(bytes > 0 ? bytes : 1);
        }
        if (!p) throw std::bad_alloc();
        return static_cast<T*>(p);
    }
    void deallocate(T* p, std::size_t) noexcept { std::free(p); }
    template <class U>
    void construct(U* p) noexcept {
        ::new (static_cast<void*>(p)) U;  // default-initialised: no zero-fill
    }
    template <class U, class... A>
    void construct(U* p, A&&... a) {
        ::new (static_cast<void*>(p)) U(std::forward<A>(a)...);
    }
    template <class U>
    bool operator==(const BufferAllocator<U>&) const noexcept { return true; }
    template <class U>
    bool operator!=(const BufferAllocator<U>&) const noexcept { return false; }
};

/// A result buffer (see BufferAllocator): a std::vector without zero-fill on resize.
template <class T>
using Buffer = std::vector<T, BufferAllocator<T>>;

/// CSR in its final form for SciPy: int32 column indices (NodeGrid caps node counts at
/// 2^31 - 1), int64 row pointers (n_rows + 1; the Python layer narrows them when nnz fits),
/// and `width` component arrays (planes) of nnz values sharing one index/indptr, e.g. Psi
/// and dPsi/dx_1 .. dPsi/dx_dim.
struct CsrPlanes {
    Index n_rows = 0;
    Index n_cols = 0;
    Buffer<std::int64_t> indptr;
    Buffer<std::int32_t> indices;
    std::vector<Buffer<double>> planes;
    Index nnz() const { return static_cast<Index>(indices.size()); }
};

/// The per-thread keys of build_csr_planes_counted (the names fill_rows uses).
struct KeySink {
    Buffer<std::uint32_t> indices;     ///< every row's keys, one per entry, in the order computed
    std::vector<std::int64_t> counts;  ///< entries per row, in the order computed
};

/// Build a CSR matrix in final form row by row, in two passes, for rows whose entries a
/// cheap pass can name (threads take contiguous row blocks: the same result for any thread
/// count; per-thread workers; interrupts polled every 64 rows): each
/// worker (make_worker(), one per thread, kept for both passes) has count(r, keys), which
/// appends one 32-bit key per entry of row r (e.g. the entry's position in a search
/// structure), and fill(r, keys, n, indices, planes), which writes the row's n entries
/// from its keys to indices[0..n) and planes[c][0..n). The counts give the final row
/// pointers first, so each row is written once, straight to its place (computed row r
/// is row order[r] of the result, order == nullptr: row r): 4 bytes of keys per entry
/// are kept between the passes instead of a thread buffer of every value (4 + 8 width
/// bytes) and its copy. The first call in a process gets every page fresh from the
/// kernel, which zeroes it: with the thread buffer that was a third of a cold 10^5-node
/// evaluation. An exception in any row is rethrown (the one of the lowest row's block).
template <class MakeWorker>
CsrPlanes build_csr_planes_counted(Index n_rows, Index n_cols, int width, int threads,
                                   const std::vector<Index>* order, MakeWorker&& make_worker, const char* what) {
    using Worker = decltype(make_worker());
    const int T = block_count(n_rows, threads, 64);
    std::vector<KeySink> sinks(T);
    std::vector<std::vector<Worker>> workers(T);  // one each (a vector: Worker need not be assignable)
    parallel_blocks(n_rows, T, [&](int t, Index r0, Index r1) {
        KeySink& sink = sinks[t];
        workers[t].push_back(make_worker());
        Worker& w = workers[t].back();
        fill_rows(sink, r0, r1, [&](Index r, KeySink& s) { w.count(r, s.indices); },
                  [&] { sink.indices.reserve(reserve_estimate(sink.indices.size(), r1 - r0)); });
    });
    check_interrupt(what);
    CsrPlanes out;
    out.n_rows = n_rows;
    out.n_cols = n_cols;
    out.indptr.assign(n_rows + 1, 0);
    auto dest = [&](Index r) { return order ? (*order)[r] : r; };
    {
        Index r = 0;
        for (const auto& s : sinks)
            for (auto c : s.counts) out.indptr[dest(r++) + 1] = c;
    }
    for (Index L = 0; L < n_rows; ++L) out.indptr[L + 1] += out.indptr[L];
    const auto nnz = static_cast<std::size_t>(out.indptr[n_rows]);
    out.indices.resize(nnz);
    out.planes.resize(width);
    for (auto& p : out.planes) p.resize(nnz);
    parallel_blocks(n_rows, T, [&](int t, Index r0, Index) {
        KeySink& s = sinks[t];
        Worker& w = workers[t].back();
        std::vector<double*> planes(width);
        std::int64_t from = 0;
        for (std::size_t i = 0; i < s.counts.size(); ++i) {
            if (i % 64 == 0 && interrupt_requested()) return;
            const Index r = r0 + static_cast<Index>(i);
            const std::int64_t c = s.counts[i], to = out.indptr[dest(r)];
            for (int k = 0; k < width; ++k) planes[k] = out.planes[k].data() + to;
            w.fill(r, s.indices.data() + from, static_cast<std::size_t>(c), out.indices.data() + to, planes.data());
            from += c;
        }
        s = KeySink();
    });
    check_interrupt(what);
    return out;
}

}  // namespace myoscale::meshfree
