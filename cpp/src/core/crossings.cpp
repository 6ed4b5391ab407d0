// Threshold-crossing detection; see crossings.hpp and SPEC.md §2.1.
#include "myoscale/core/crossings.hpp"

#include <cmath>
#include <string>

#include "myoscale/core/validate.hpp"

namespace myoscale {

void validate(const CrossingOptions& opt) {
    require_finite("level", opt.level);
    require_nonnegative("refractory", opt.refractory);
    if (opt.has_rearm_level) {
        require_finite("rearm_level", opt.rearm_level);
        // The re-arm level must lie on the side the signal comes from, or the
        // detector could never re-arm (or re-arm before crossing at all).
        const bool ok = opt.direction == CrossingDirection::Down ? opt.rearm_level > opt.level
                                                                 : opt.rearm_level < opt.level;
        if (!ok)
            throw InputError(std::string("rearm_level (") + format_number(opt.rearm_level) + ") must be " +
                             (opt.direction == CrossingDirection::Down ? "above" : "below") +
                             " the threshold level (" + format_number(opt.level) + ") for " +
                             (opt.direction == CrossingDirection::Down ? "downward" : "upward") +
                             " crossings");
    }
}

CrossingDetector::CrossingDetector(Index n_signals, const CrossingOptions& opt)
    : n_(n_signals), opt_(opt) {
    require_at_least("n_signals", n_signals, 0);
    validate(opt_);
    y_prev_.assign(n_, 0.0);
    armed_.assign(n_, 1);
    returned_.assign(n_, 1);
    last_event_.assign(n_, -INFINITY);
    counts_.assign(n_, 0);
}

bool CrossingDetector::crosses(double y_prev, double y) const {
    return opt_.direction == CrossingDirection::Down ? (y_prev > opt_.level && opt_.level >= y)
                                                     : (y_prev < opt_.level && opt_.level <= y);
}

bool CrossingDetector::past_rearm(double y) const {
    const double r = opt_.has_rearm_level ? opt_.rearm_level : opt_.level;
    return opt_.direction == CrossingDirection::Down ? y > r : y < r;
}

Index CrossingDetector::update(double s, const double* y) {
    if (!std::isfinite(s)) throw InputError("crossing detector: coordinate must be finite");
    if (!started_) {
        for (Index i = 0; i < n_; ++i) y_prev_[i] = y[i];
        s_prev_ = s;
        started_ = true;
        return 0;
    }
    if (!(s > s_prev_))
        throw InputError("crossing detector: coordinates must be strictly increasing (got " +
                         format_number(s) + " after " + format_number(s_prev_) + ")");
    Index found = 0;
    for (Index i = 0; i < n_; ++i) {
        const double yp = y_prev_[i], yc = y[i];
        // Re-arm once the signal has been back past the re-arm level (at any
        // sample since the event) and the refractory time has passed.
        if (!armed_[i]) {
            if (past_rearm(yc)) returned_[i] = 1;
            if (returned_[i] && s - last_event_[i] >= opt_.refractory) armed_[i] = 1;
        }
        if (armed_[i] && crosses(yp, yc) &&
            (opt_.max_events < 0 || counts_[i] < opt_.max_events)) {
            double at = s;
            if (opt_.interpolate) {
                const double frac = (opt_.level - yp) / (yc - yp);  // yc != yp when crossing
                at = s_prev_ + frac * (s - s_prev_);
            }
            events_.push_back({i, at});
            last_event_[i] = at;
            armed_[i] = 0;
            returned_[i] = 0;
            ++counts_[i];
            ++found;
        }
        y_prev_[i] = yc;
    }
    s_prev_ = s;
    return found;
}

std::vector<double> detect_crossings(const double* s, const double* y, Index n,
                                     const CrossingOptions& opt) {
    CrossingDetector det(1, opt);
    for (Index k = 0; k < n; ++k) det.update(s[k], y + k);
    std::vector<double> out;
    out.reserve(det.events().size());
    for (const auto& e : det.events()) out.push_back(e.coordinate);
    return out;
}

RaggedTimes detect_crossings_columns(const double* s, const double* y, Index n_samples,
                                     Index n_signals, const CrossingOptions& opt) {
    CrossingDetector det(n_signals, opt);
    for (Index k = 0; k < n_samples; ++k) det.update(s[k], y + k * n_signals);
    RaggedTimes out;
    out.indptr.assign(n_signals + 1, 0);
    for (const auto& e : det.events()) ++out.indptr[e.signal + 1];
    for (Index i = 0; i < n_signals; ++i) out.indptr[i + 1] += out.indptr[i];
    out.values.resize(det.events().size());
    std::vector<std::int64_t> fill(out.indptr.begin(), out.indptr.end() - 1);
    // Events are in time order, so each signal's list comes out sorted.
    for (const auto& e : det.events()) out.values[fill[e.signal]++] = e.coordinate;
    return out;
}

}  // namespace myoscale
