#include "granular_langevin/core/measure/height_profile.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

namespace granular_langevin::core {

HeightProfile::HeightProfile(double bin, std::size_t max_bins) : bin_(bin), max_bins_(max_bins) {
  if (!(bin > 0.0) || !std::isfinite(bin)) throw std::invalid_argument("profile bin must be > 0 and finite");
}

std::size_t HeightProfile::max_bins_for(int blocks, double memory_bytes) {
  // A count per block, then a z, a density and an error per bin as doubles and as JSON text.
  const double per_bin = 8.0 * double(std::max(blocks, 1)) + 3.0 * (8.0 + 32.0);  // [bytes]
  const double bins = std::floor(memory_bytes / 8.0 / per_bin);
  return static_cast<std::size_t>(std::clamp(bins, 1024.0, double(kMaxBins)));
}

void HeightProfile::start_block() { blocks_.emplace_back(); }

void HeightProfile::add_frame(const std::vector<double>& z) {
  if (blocks_.empty()) start_block();
  Block& b = blocks_.back();
  for (const double h : z) {
    if (h < 0.0) {
      ++below_;
      continue;
    }
    const double k = std::floor(h / bin_);
    if (!(k < double(max_bins_))) {
      ++above_;
      continue;
    }
    const auto i = static_cast<std::size_t>(k);
    if (i >= b.counts.size()) b.counts.resize(i + 1, 0);
    ++b.counts[i];
  }
  ++b.frames;
}

long long HeightProfile::frames() const {
  long long n = 0;
  for (const Block& b : blocks_) n += b.frames;
  return n;
}

std::size_t HeightProfile::bins() const {
  std::size_t n = 0;
  for (const Block& b : blocks_) n = std::max(n, b.counts.size());
  return n;
}

std::vector<long long> HeightProfile::counts() const {
  std::vector<long long> c(bins(), 0);
  for (const Block& b : blocks_)
    for (std::size_t i = 0; i < b.counts.size(); ++i) c[i] += b.counts[i];
  return c;
}

double HeightProfile::per_count(const Scene& s) const {
  // 3D: spheres per volume times the sphere volume; 2D: disks per area times the disk area; 1D:
  // per length times d.
  const double d = s.diameter;
  if (s.dimension == 3) return M_PI * d * d * d / 6.0 / (s.width * s.depth * bin_);
  return s.dimension == 2 ? M_PI * d * d / 4.0 / (s.width * bin_) : d / bin_;
}

std::vector<double> HeightProfile::density(const Scene& s) const {
  std::vector<double> rho(bins(), 0.0);
  const long long n = frames();
  if (n == 0) return rho;
  const std::vector<long long> c = counts();
  for (std::size_t i = 0; i < c.size(); ++i) rho[i] = double(c[i]) * per_count(s) / double(n);
  return rho;
}

std::vector<double> HeightProfile::density_error(const Scene& s) const {
  std::vector<double> mean(bins(), 0.0), ss(bins(), 0.0);
  std::size_t used = 0;
  for (const Block& b : blocks_) {
    if (b.frames == 0) continue;
    ++used;
    for (std::size_t i = 0; i < mean.size(); ++i) {
      const double x = i < b.counts.size() ? double(b.counts[i]) * per_count(s) / double(b.frames) : 0.0;
      const double delta = x - mean[i];  // Welford
      mean[i] += delta / double(used);
      ss[i] += delta * (x - mean[i]);
    }
  }
  std::vector<double> err(mean.size(), std::numeric_limits<double>::quiet_NaN());
  if (used < 2) return err;
  for (std::size_t i = 0; i < err.size(); ++i) err[i] = std::sqrt(ss[i] / double(used - 1) / double(used));
  return err;
}

nlohmann::json HeightProfile::to_json(const Scene& s) const {
  nlohmann::json j;
  std::vector<double> z_hat(bins());
  for (std::size_t i = 0; i < z_hat.size(); ++i) z_hat[i] = (double(i) + 0.5) * bin_ / s.diameter;
  const std::string key = s.dimension >= 2 ? "packing_fraction" : "line_fraction";
  j["bin_hat"] = bin_ / s.diameter;
  j["frames"] = frames();
  j["blocks"] = blocks_.size();
  j["z_hat"] = z_hat;
  j[key] = density(s);
  j[key + "_err"] = density_error(s);
  j["above"] = above_;
  j["below"] = below_;
  return j;
}

nlohmann::json snapshot_json(const std::vector<double>& x, const std::vector<double>& y, const std::vector<double>& z,
                             const Scene& s) {
  nlohmann::json j;
  const auto in_d = [&s](std::vector<double> v) {
    for (double& e : v) e /= s.diameter;
    return v;
  };
  j["z"] = in_d(z);
  if (s.dimension >= 2) j["x"] = in_d(x);
  if (s.dimension == 3) j["y"] = in_d(y);
  return j;
}

}  // namespace granular_langevin::core
