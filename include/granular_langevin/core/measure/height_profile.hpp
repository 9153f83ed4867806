// Time-averaged density against height (the packing-fraction profiles of the paper's Fig. 10)
// and the last configuration (its snapshots). Heights are lab-frame centre heights z above the
// plate's mean position (or the wall, or the floor) at z = 0.
#pragma once

#include <nlohmann/json.hpp>

#include <cstdint>
#include <vector>

#include "granular_langevin/core/scene.hpp"

namespace granular_langevin::core {

class HeightProfile {
 public:
  // bin: bin width [length], > 0. Heights above max_bins * bin are counted in `above` rather
  // than growing the histogram without bound (reported, never silently lost).
  explicit HeightProfile(double bin, std::size_t max_bins = kMaxBins);
  static constexpr std::size_t kMaxBins = std::size_t{1} << 22;
  // The bins that `blocks` blocks of counts, and the summary's three columns of them, may hold
  // in an eighth of `memory_bytes` (at most kMaxBins): a fine bin over a tall gas with many
  // blocks would otherwise grow past the memory.
  static std::size_t max_bins_for(int blocks, double memory_bytes);

  void start_block();                            // later frames go into a new batch-means block
  void add_frame(const std::vector<double>& z);  // all centre heights at one instant [length]

  double bin() const { return bin_; }
  long long frames() const;
  long long above() const { return above_; }
  long long below() const { return below_; }  // z < 0: a plate scene's trough is below 0
  std::vector<long long> counts() const;      // over all blocks

  // 2D: packing fraction n(z) pi d^2 / 4 (n per area, L = scene.width); 1D: line fraction
  // n(z) d. Per bin, averaged over all frames; the error from batch means over the blocks
  // (NaN with fewer than two blocks).
  std::vector<double> density(const Scene& scene) const;
  std::vector<double> density_error(const Scene& scene) const;

  // z_hat (bin centres / d), the density and its error, frames, and the out-of-range counts.
  nlohmann::json to_json(const Scene& scene) const;

 private:
  struct Block {
    std::vector<long long> counts;  // grows with the highest height seen
    long long frames = 0;
  };
  double per_count(const Scene& scene) const;  // density of one count in one frame
  std::size_t bins() const;

  double bin_;
  std::size_t max_bins_;
  std::vector<Block> blocks_;
  long long above_ = 0, below_ = 0;
};

// Positions at one instant, in units of d: {"z": [...]} and in 2D {"x": [...]} too.
nlohmann::json snapshot_json(const std::vector<double>& x, const std::vector<double>& y, const std::vector<double>& z,
                             const Scene& scene);

}  // namespace granular_langevin::core
