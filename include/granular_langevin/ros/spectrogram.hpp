// A rolling spectrogram of the analyzer's fixed-grid spectrum, as an image a person can read in
// RViz's Image panel or rqt_image_view: one column per analysis (the newest at the right), w-hat
// on a log axis with decade ticks and labels, log10 of the scaled power as a colour with its
// colour bar and range, and the fitted Omega-hat of each analysis marked in white.
#pragma once

#include <sensor_msgs/Image.h>

#include <deque>
#include <vector>

namespace granular_langevin::ros_wrappers {

class Spectrogram {
 public:
  static constexpr std::size_t kColumns = 120;  // analyses shown [columns]
  static constexpr int kCell = 4;               // pixels per cell side
  // Decades of w-hat the grid spans: bin k at 10^(low + (k + 0.5) / per_decade).
  Spectrogram(int low_decade, int bins_per_decade) : low_(low_decade), per_decade_(bins_per_decade) {}
  // One analysis: its Spectrum::grid_power, and its fitted Omega-hat (NaN: no fit).
  void add(const std::vector<double>& grid_power, double omega_hat);
  sensor_msgs::Image image() const;  // rgb8
  bool empty() const { return columns_.empty(); }

 private:
  struct Column {
    std::vector<double> power;
    double omega_hat;
  };
  int low_, per_decade_;
  std::deque<Column> columns_;
};

}  // namespace granular_langevin::ros_wrappers
