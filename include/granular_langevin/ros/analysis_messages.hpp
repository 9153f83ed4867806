// An analysis as ROS messages: the scalar fits (rqt_plot-able) and the spectrum arrays.
#pragma once

#include "granular_langevin/LangevinFit.h"
#include "granular_langevin/PlateFit.h"
#include "granular_langevin/Spectrum.h"
#include "granular_langevin/ThermalFit.h"
#include "granular_langevin/analysis/record_analysis.hpp"

namespace granular_langevin::ros_wrappers {

LangevinFit fit_message(const analysis::RecordAnalysis& a);
PlateFit plate_fit_message(const analysis::PlateAnalysis& p);
ThermalFit thermal_fit_message(const analysis::ThermalAnalysis& t);
// The fixed display grid of the Spectrum message, in decades of w-hat.
inline constexpr int kGridLowDecade = -3, kGridHighDecade = 3;
// Raw arrays averaged in consecutive blocks so that at most max_ordinates remain.
Spectrum spectrum_message(const analysis::RecordAnalysis& a, std::size_t max_ordinates);

}  // namespace granular_langevin::ros_wrappers
