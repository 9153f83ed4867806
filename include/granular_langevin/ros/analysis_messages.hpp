// An analysis as ROS messages: the scalar fits (rqt_plot-able) and the spectrum arrays.
#pragma once

#include "granular_langevin/FitProgress.h"
#include "granular_langevin/LangevinFit.h"
#include "granular_langevin/PartialFit.h"
#include "granular_langevin/PlateFit.h"
#include "granular_langevin/Spectrum.h"
#include "granular_langevin/ThermalFit.h"
#include "granular_langevin/analysis/record_analysis.hpp"

#include <deque>
#include <optional>
#include <string>
#include <vector>

namespace granular_langevin::ros_wrappers {

// Band `band`'s fit (from 0), or nothing where that band has none: a fit message never
// carries NaN in place of a fit.
std::optional<LangevinFit> fit_message(const analysis::RecordAnalysis& a, std::size_t band = 0);
// The same band's fit of the partial spectrum of Z given E_K (analysis option partial), where it
// stands: its numbers are those of analyze_bag's fits[i].partial (partial_json).
std::optional<PartialFit> partial_fit_message(const analysis::RecordAnalysis& a, std::size_t band = 0);

// What the analyzer knows beside the analysis: the record as received, and its pace.
struct ProgressContext {
  std::uint64_t record_samples = 0;  // samples per replica received (also before 64)
  double record_time = 0.0;          // the simulated time they span [time]
  std::uint32_t segments = 0;        // records started
  double pace_time_per_s = 0.0;      // simulated time per wall second the record grew by [time/s]
  double pace_c_over_g_per_s = 0.0;  // the same in c/g
  double c_over_g_guess = 0.0;       // before the moments: the scene's own estimate [time]
};
FitProgress progress_message(const analysis::RecordAnalysis& a, const ProgressContext& context);
// "T = 7.3 c/g of ~170 needed: ~8 h at this pace; real_time_factor 500 gives it in ~60 s. "
std::string forecast_text(const FitProgress& m, const ProgressContext& context);
std::string duration_text(double seconds);  // "45 s", "12 min", "8 h", "3 days"
PlateFit plate_fit_message(const analysis::PlateAnalysis& p, int dimension);
ThermalFit thermal_fit_message(const analysis::ThermalAnalysis& t, int dimension);
// The fixed display grid of the Spectrum message, in decades of w-hat.
inline constexpr int kGridLowDecade = -3, kGridHighDecade = 3, kGridBinsPerDecade = 10;
// The analysis's spectrum on that grid (every bin NaN for a record too short to analyse).
analysis::BinnedSpectrum display_grid(const analysis::RecordAnalysis& a);
// Raw arrays averaged in consecutive blocks so that at most max_ordinates remain.
Spectrum spectrum_message(const analysis::RecordAnalysis& a, std::size_t max_ordinates);

}  // namespace granular_langevin::ros_wrappers
