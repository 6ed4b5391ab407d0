// Motor units: fibre counts (SPEC.md §4, dissertation §3.1.1 eq 3.1) and
// recruitment with rate coding after Fuglevand, Winter & Patla (1993),
// "Models of recruitment and rate coding organization in motor-unit pools",
// J. Neurophysiol. 70(6):2470-2488.
//
// Fibre counts (§4):  y_i = a exp[(ln R / d)(i - 1)], i = 1..n, with d = n - 1
// (default, gives y_n = aR) or d = n (the printed form, y_n = a R^{(n-1)/n}).
//
// Recruitment (Fuglevand 1993, as issue 6 fixes it), for excitatory drive E:
//   RTE_i = exp(ln(RR) i / n)                      recruitment threshold, i = 1..n
//   r_i(E) = min(MFR + g_e (E - RTE_i), PFR_i)     for E >= RTE_i, else 0 (not firing)
//   PFR_i  = PFR1 - PFRD RTE_i / RTE_n              peak firing rate
// Inter-spike interval after a spike at s: ISI = (1/r_i(E(s))) (1 + cv z),
// z ~ N(0, 1) clipped to [-3, 3] (cv < 1/3 keeps ISI > 0); cv = 0 is deterministic.
#pragma once

#include <cstdint>
#include <vector>

#include "myoscale/core/parameters.hpp"
#include "myoscale/core/types.hpp"

namespace myoscale::chemistry {

enum class MuExponentConvention {
    NMinus1,  ///< ln R/(n - 1): y_n = a R (default, consistent with R = y_n/y_1)
    N,        ///< ln R/n as printed in the dissertation: y_n = a R^{(n-1)/n}
};

/// §4 fibre-count parameters (defaults: MU-1, a = 10, R = 100).
struct FibreCountParameters {
    double a = 10.0;   ///< fibres in the smallest unit, y_1
    double R = 100.0;  ///< size ratio y_n/y_1 (n-1 convention)
};

/// The table of the fibre counts (model "motor_units", named set "mu_1").
const StructTable<FibreCountParameters>& fibre_count_parameter_table();

/// y_1..y_n of §4 (a > 0 fibres in the smallest unit, n >= 1 units, R >= 1
/// ratio; ranges by the table); n is refused above the memory budget.
std::vector<double> motor_unit_fibre_counts(const FibreCountParameters& p, Index n, MuExponentConvention convention);
inline std::vector<double> motor_unit_fibre_counts(double a, Index n, double R, MuExponentConvention convention) {
    return motor_unit_fibre_counts(FibreCountParameters{a, R}, n, convention);
}

/// Fuglevand 1993 defaults (units: drive E dimensionless, rates in Hz).
struct RecruitmentParameters {
    double recruitment_range = 30.0;     ///< RR: thresholds run from RR^{1/n} to RTE_n = RR
    double min_firing_rate = 8.0;        ///< MFR [Hz], rate at recruitment
    double gain = 1.0;                   ///< g_e [Hz per unit drive]
    double peak_rate_first = 35.0;       ///< PFR1 [Hz]
    double peak_rate_difference = 10.0;  ///< PFRD [Hz]
};

/// The one declaration of the recruitment parameters (model "recruitment",
/// named set "fuglevand_1993" = the defaults).
const StructTable<RecruitmentParameters>& recruitment_parameter_table();

/// Range check by the table, then PFR1 - PFRD >= MFR (the last unit's peak
/// rate is not below the rate at recruitment).
void validate(const RecruitmentParameters& p);

/// RTE_i = exp(ln(RR) i/n), i = 1..n (n refused above the memory budget).
std::vector<double> recruitment_thresholds(Index n_units, double recruitment_range);

/// Peak rate PFR_i of the unit with threshold rte, largest threshold rte_n.
inline double peak_firing_rate(double rte, double rte_n, const RecruitmentParameters& p) {
    return p.peak_rate_first - p.peak_rate_difference * rte / rte_n;
}

/// r_i(E) [Hz]; 0 below threshold.
inline double firing_rate(double drive, double rte, double rte_n, const RecruitmentParameters& p) {
    if (!(drive >= rte)) return 0.0;
    const double r = p.min_firing_rate + p.gain * (drive - rte);
    const double peak = peak_firing_rate(rte, rte_n, p);
    return r < peak ? r : peak;
}

/// Spike trains of n_units units for a drive E sampled at strictly increasing
/// times t (linear interpolation between samples). A unit (re)starts firing at
/// the first sample with E >= RTE_i; after a spike at s the next one is at
/// s + ISI(r_i(E(s))) if that time is <= t_last and E is still >= RTE_i there,
/// otherwise the train pauses until the next sample at or above threshold.
/// Randomness: one std::mt19937_64 stream per unit seeded from (seed, unit)
/// with Box-Muller normals, so a unit's train does not depend on the others.
/// Before generating, an upper bound of the spike count (every unit that the
/// drive ever recruits firing at its peak rate with the shortest interval
/// (1 - 3 cv)/PFR_i, restarting at most once per sample) is refused above the
/// memory budget.
struct SpikeTrains {
    std::vector<std::int64_t> indptr;  ///< n_units + 1
    std::vector<double> times;
};
SpikeTrains motor_unit_spike_trains(const double* t, const double* drive, Index n_samples, Index n_units,
                                    const RecruitmentParameters& p, double cv, std::uint64_t seed);

}  // namespace myoscale::chemistry
