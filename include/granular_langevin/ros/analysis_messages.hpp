// An analysis as ROS messages: the scalar fits (rqt_plot-able) and the spectrum arrays.
#pragma once

#include "granular_langevin/LangevinFit.h"
#include "granular_langevin/PlateFit.h"
#include "granular_langevin/Spectrum.h"
#include "granular_langevin/ThermalFit.h"
#include "granular_langevin/analysis/record_analysis.hpp"

#include <sensor_msgs/Image.h>

#include <deque>
#include <vector>

namespace granular_langevin::ros_wrappers {

// A rolling spectrogram of the fixed-grid spectrum: one column per analysis, the newest at the
// right, low frequencies at the bottom, log10 of the scaled power as a colour (dark blue low,
// yellow high, black where no ordinate fell), each cell kCell x kCell pixels; for
// rqt_image_view or RViz's Image display.
class Spectrogram {
 public:
  static constexpr std::size_t kColumns = 120;  // analyses shown [columns]
  static constexpr int kCell = 4;               // pixels per cell side
  void add(const std::vector<double>& grid_power);  // one analysis's Spectrum::grid_power
  sensor_msgs::Image image() const;                 // rgb8
  bool empty() const { return columns_.empty(); }

 private:
  std::deque<std::vector<double>> columns_;
};

LangevinFit fit_message(const analysis::RecordAnalysis& a);
PlateFit plate_fit_message(const analysis::PlateAnalysis& p);
ThermalFit thermal_fit_message(const analysis::ThermalAnalysis& t);
// The fixed display grid of the Spectrum message, in decades of w-hat.
inline constexpr int kGridLowDecade = -3, kGridHighDecade = 3;
// The analysis's spectrum on that grid (every bin NaN for a record too short to analyse).
analysis::BinnedSpectrum display_grid(const analysis::RecordAnalysis& a);
// Raw arrays averaged in consecutive blocks so that at most max_ordinates remain.
Spectrum spectrum_message(const analysis::RecordAnalysis& a, std::size_t max_ordinates);

}  // namespace granular_langevin::ros_wrappers
