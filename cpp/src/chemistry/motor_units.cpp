// Motor units and recruitment; see motor_units.hpp, SPEC.md §4, Fuglevand et al. 1993.
#include "myoscale/chemistry/motor_units.hpp"

#include <algorithm>
#include <cmath>
#include <random>
#include <string>

#include "myoscale/core/errors.hpp"
#include "myoscale/core/memory.hpp"
#include "myoscale/core/validate.hpp"

namespace myoscale::chemistry {

const StructTable<FibreCountParameters>& fibre_count_parameter_table() {
    static const StructTable<FibreCountParameters> table = [] {
        const std::string src = "SPEC.md §4 (dissertation §3.1.1 eq 3.1)";
        StructTable<FibreCountParameters> t("motor_units", "Fibres per motor unit, y_i = a exp[(ln R / d)(i - 1)]", src);
        t.add(&FibreCountParameters::a, "a", "1", "fibres in the smallest unit y_1", src, greater_than(0.0))
            .add(&FibreCountParameters::R, "R", "1", "size ratio y_n/y_1 (n-1 convention)", src, at_least(1.0))
            .with_set("mu_1", "SPEC.md §4 MU-1 (a = 10, R = 100; the defaults)", "SPEC.md §4, MU-1", {});
        return t;
    }();
    return table;
}

std::vector<double> motor_unit_fibre_counts(const FibreCountParameters& p, Index n, MuExponentConvention convention) {
    fibre_count_parameter_table().validate(p);
    const double a = p.a, R = p.R;
    require_at_least("n (number of motor units)", n, 1);
    require_memory("fibre counts of " + std::to_string(n) + " motor units", 8.0 * static_cast<double>(n));
    const double d = convention == MuExponentConvention::NMinus1 ? static_cast<double>(n - 1) : static_cast<double>(n);
    if (n == 1 && convention == MuExponentConvention::NMinus1) return {a};  // ln R/0: a single unit has y_1 = a
    const double b = std::log(R) / d;
    std::vector<double> y(static_cast<size_t>(n));
    for (Index i = 0; i < n; ++i) y[static_cast<size_t>(i)] = a * std::exp(b * static_cast<double>(i));
    return y;
}

const StructTable<RecruitmentParameters>& recruitment_parameter_table() {
    static const StructTable<RecruitmentParameters> table = [] {
        const std::string src = "Fuglevand, Winter & Patla (1993) J. Neurophysiol. 70:2470-2488";
        StructTable<RecruitmentParameters> t("recruitment",
                                             "Motor-unit recruitment and rate coding (drive E dimensionless, rates in Hz)",
                                             src + "; SPEC.md §4");
        t.add(&RecruitmentParameters::recruitment_range, "recruitment_range", "1",
              "RR: thresholds RTE_i = exp(ln(RR) i/n) run from RR^(1/n) to RR", src, at_least(1.0))
            .add(&RecruitmentParameters::min_firing_rate, "min_firing_rate", "Hz", "MFR, the rate at recruitment", src,
                 greater_than(0.0))
            .add(&RecruitmentParameters::gain, "gain", "Hz", "g_e, rate per unit of (dimensionless) drive", src,
                 at_least(0.0))
            .add(&RecruitmentParameters::peak_rate_first, "peak_rate_first", "Hz", "PFR1, peak rate of the first unit",
                 src, greater_than(0.0))
            .add(&RecruitmentParameters::peak_rate_difference, "peak_rate_difference", "Hz",
                 "PFRD: PFR_i = PFR1 - PFRD RTE_i/RTE_n", src, at_least(0.0))
            .with_set("fuglevand_1993", "the defaults of Fuglevand et al. (1993)",
                      src + ": RR = 30, MFR = 8 Hz, g_e = 1 Hz/unit drive, PFR1 = 35 Hz, PFRD = 10 Hz; thresholds "
                            "RTE_i = exp(ln(RR) i/n) as issue 6 states",
                      {});
        return t;
    }();
    return table;
}

void validate(const RecruitmentParameters& p) {
    recruitment_parameter_table().validate(p);
    // The last unit (RTE_i/RTE_n = 1) has the lowest peak rate.
    if (!(p.peak_rate_first - p.peak_rate_difference >= p.min_firing_rate))
        throw InputError("recruitment: the peak rate of the last unit PFR1 - PFRD (" +
                         format_number(p.peak_rate_first - p.peak_rate_difference) +
                         " Hz) must be >= min_firing_rate (" + format_number(p.min_firing_rate) + " Hz)");
}

std::vector<double> recruitment_thresholds(Index n_units, double recruitment_range) {
    require_at_least("n_units", n_units, 1);
    require_finite("recruitment_range (RR)", recruitment_range);
    if (!(recruitment_range >= 1.0))
        throw InputError("recruitment_range (RR) must be >= 1, got " + format_number(recruitment_range));
    require_memory("recruitment thresholds of " + std::to_string(n_units) + " motor units",
                   8.0 * static_cast<double>(n_units));
    const double b = std::log(recruitment_range) / static_cast<double>(n_units);
    std::vector<double> rte(static_cast<size_t>(n_units));
    for (Index i = 0; i < n_units; ++i) rte[static_cast<size_t>(i)] = std::exp(b * static_cast<double>(i + 1));
    return rte;
}

namespace {

/// Standard normal by Box-Muller on a standard-specified engine, so the stream
/// is the same with every standard library (std::normal_distribution is not).
class Normal {
public:
    explicit Normal(std::uint64_t seed, std::uint64_t unit) {
        std::seed_seq sq{static_cast<std::uint32_t>(seed), static_cast<std::uint32_t>(seed >> 32),
                         static_cast<std::uint32_t>(unit), static_cast<std::uint32_t>(unit >> 32)};
        eng_.seed(sq);
    }
    double operator()() {
        if (has_spare_) {
            has_spare_ = false;
            return spare_;
        }
        const double u1 = (static_cast<double>(eng_() >> 11) + 1.0) * 0x1.0p-53;  // (0, 1]
        const double u2 = static_cast<double>(eng_() >> 11) * 0x1.0p-53;          // [0, 1)
        const double r = std::sqrt(-2.0 * std::log(u1));
        const double th = 6.283185307179586 * u2;
        spare_ = r * std::sin(th);
        has_spare_ = true;
        return r * std::cos(th);
    }

private:
    std::mt19937_64 eng_;
    bool has_spare_ = false;
    double spare_ = 0.0;
};

/// E at time s by linear interpolation; k is a cursor with t[k] <= s (monotone use).
double drive_at(const double* t, const double* e, Index n, double s, Index& k) {
    while (k + 1 < n && t[k + 1] <= s) ++k;
    if (k + 1 >= n) return e[n - 1];
    const double f = (s - t[k]) / (t[k + 1] - t[k]);
    return e[k] + f * (e[k + 1] - e[k]);
}

void unit_train(const double* t, const double* e, Index n, double rte, double rte_n, const RecruitmentParameters& p,
                double cv, Normal& rng, std::vector<double>& out) {
    const double t_last = t[n - 1];
    Index k = 0;       // interpolation cursor
    Index scan = 0;    // next sample to test for (re)recruitment
    while (scan < n) {
        while (scan < n && !(e[scan] >= rte)) ++scan;  // wait for recruitment
        if (scan >= n) break;
        double s = t[scan];
        while (true) {
            out.push_back(s);
            const double rate = firing_rate(drive_at(t, e, n, s, k), rte, rte_n, p);
            double z = cv > 0.0 ? rng() : 0.0;
            z = std::max(-3.0, std::min(3.0, z));
            const double next = s + (1.0 + cv * z) / rate;
            if (next > t_last) return;
            if (!(drive_at(t, e, n, next, k) >= rte)) {  // de-recruited: pause the train
                scan = std::upper_bound(t, t + n, next) - t;
                break;
            }
            s = next;
        }
    }
}

}  // namespace

SpikeTrains motor_unit_spike_trains(const double* t, const double* drive, Index n_samples, Index n_units,
                                    const RecruitmentParameters& p, double cv, std::uint64_t seed) {
    validate(p);
    require_at_least("number of drive samples", n_samples, 2);
    require_at_least("n_units", n_units, 1);
    require_nonnegative("cv (coefficient of variation of the inter-spike interval)", cv);
    if (!(cv < 1.0 / 3.0))
        throw InputError("cv must be < 1/3 (with z clipped to [-3, 3] this keeps every interval > 0), got " +
                         format_number(cv));
    for (Index k = 0; k < n_samples; ++k) {
        require_finite("drive", drive[k]);
        require_finite("drive times", t[k]);
        if (k > 0 && !(t[k] > t[k - 1]))
            throw InputError("drive times must be strictly increasing: " + format_number(t[k]) + " follows " +
                             format_number(t[k - 1]));
    }
    const auto rte = recruitment_thresholds(n_units, p.recruitment_range);
    const double rte_n = rte.back();
    {
        // Upper bound of the spikes: each unit the drive ever recruits fires at
        // most every (1 - 3 cv)/PFR_i over [t_0, t_last], plus one restart per sample.
        const double e_max = *std::max_element(drive, drive + n_samples);
        const double span = t[n_samples - 1] - t[0];
        double spikes = 0.0;
        for (Index i = 0; i < n_units; ++i) {
            const double r = rte[static_cast<size_t>(i)];
            if (!(e_max >= r)) continue;
            spikes += span * peak_firing_rate(r, rte_n, p) / (1.0 - 3.0 * cv) + static_cast<double>(n_samples);
        }
        require_memory("spike trains of " + std::to_string(n_units) + " motor units over " + format_number(span) +
                           " s (up to " + format_number(spikes) + " spikes)",
                       8.0 * spikes + 8.0 * static_cast<double>(n_units + 1));
    }
    SpikeTrains st;
    st.indptr.assign(static_cast<size_t>(n_units) + 1, 0);
    for (Index i = 0; i < n_units; ++i) {
        Normal rng(seed, static_cast<std::uint64_t>(i));
        unit_train(t, drive, n_samples, rte[static_cast<size_t>(i)], rte_n, p, cv, rng, st.times);
        st.indptr[static_cast<size_t>(i) + 1] = static_cast<std::int64_t>(st.times.size());
    }
    return st;
}

}  // namespace myoscale::chemistry
