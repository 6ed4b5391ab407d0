// Threshold-crossing detection for sampled signals (SPEC.md §0, §1.2, §2.1).
//
// One detector serves every "first time V crosses a level" measurement in the
// project: HH arrival times (upward, interpolated, §1.2), FHN front positions
// (upward over space, interpolated, §1.3), FHN arrival times (downward, end of
// the crossing step, §0), neuromuscular-junction events and calcium pulse
// times (downward with a re-arm rule, §2.1).
//
// Crossing rule, samples (s_{k-1}, y_{k-1}) -> (s_k, y_k):
//   downward: y_{k-1} >  level >= y_k
//   upward:   y_{k-1} <  level <= y_k
// The event coordinate is s_k (the end of the step, SPEC.md §0) or, with
// interpolation, the linear interpolant's root in [s_{k-1}, s_k].
//
// Re-arm rule (§2.1): after an event the detector is disarmed until the signal
// has returned past the re-arm level (above it for downward detection, below it
// for upward detection) and at least `refractory` has passed since the event.
// Without a re-arm level, returning past the threshold itself re-arms.
#pragma once

#include <cstdint>
#include <vector>

#include "myoscale/core/types.hpp"

namespace myoscale {

enum class CrossingDirection { Up, Down };

struct CrossingOptions {
    double level = 0.0;
    CrossingDirection direction = CrossingDirection::Down;
    bool interpolate = false;
    bool has_rearm_level = false;  ///< false: re-arm on returning past `level`
    double rearm_level = 0.0;
    double refractory = 0.0;  ///< minimum time between events (>= 0)
    Index max_events = -1;    ///< stop after this many events (-1: all)
};

/// Check the options' consistency (finite level, re-arm level on the rest side
/// of the threshold, refractory >= 0); throws InputError.
void validate(const CrossingOptions& opt);

/// Streaming detector for many signals at once (one state per signal), for use
/// inside time-stepping loops: call update() after every step.
class CrossingDetector {
public:
    CrossingDetector(Index n_signals, const CrossingOptions& opt);

    /// Feed the samples y (n_signals) at coordinate s (strictly increasing
    /// across calls). Returns the number of new events; their signal indices and
    /// coordinates are appended to events().
    Index update(double s, const double* y);

    struct Event {
        Index signal;
        double coordinate;
    };
    const std::vector<Event>& events() const { return events_; }
    Index n_signals() const { return n_; }

    /// Number of events each signal has produced.
    const std::vector<Index>& counts() const { return counts_; }

private:
    bool crosses(double y_prev, double y) const;
    bool past_rearm(double y) const;

    Index n_;
    CrossingOptions opt_;
    bool started_ = false;
    double s_prev_ = 0.0;
    std::vector<double> y_prev_;
    std::vector<std::uint8_t> armed_;
    std::vector<std::uint8_t> returned_;
    std::vector<double> last_event_;
    std::vector<Index> counts_;
    std::vector<Event> events_;
};

/// All crossings of one sampled signal y(s); s strictly increasing.
std::vector<double> detect_crossings(const double* s, const double* y, Index n,
                                     const CrossingOptions& opt);

/// Crossings of each column of a row-major (n_samples x n_signals) array:
/// ragged result in CSR form (indptr has n_signals + 1 entries).
struct RaggedTimes {
    std::vector<std::int64_t> indptr;
    std::vector<double> values;
};
RaggedTimes detect_crossings_columns(const double* s, const double* y, Index n_samples,
                                     Index n_signals, const CrossingOptions& opt);

}  // namespace myoscale
