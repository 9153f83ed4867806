#include "granular_langevin/ros/telemetry.hpp"

namespace granular_langevin::ros_wrappers {

TelemetryBatch to_messages(const std::vector<core::Sample>& samples, std::uint64_t first,
                           double interval, core::SampleChannels channels) {
  TelemetryBatch b;
  const std::size_t n = samples.size();
  const ros::Time stamp(n ? samples.back().t : 0.0);
  b.com.header.stamp = stamp;
  b.com.first_sample = first;
  b.com.t_first = n ? samples.front().t : 0.0;
  b.com.sample_interval = interval;
  b.com.Z.resize(n);
  b.com.V_z.resize(n);
  b.com.E_K.resize(n);
  for (std::size_t k = 0; k < n; ++k) {
    b.com.Z[k] = samples[k].Z;
    b.com.V_z[k] = samples[k].V_z;
    b.com.E_K[k] = samples[k].E_K;
  }
  if (channels.horizontal) {
    HorizontalTelemetry h;
    h.header.stamp = stamp;
    h.first_sample = first;
    h.E_K_x.resize(n);
    for (std::size_t k = 0; k < n; ++k) h.E_K_x[k] = samples[k].E_K_x;
    b.horizontal = std::move(h);
  }
  if (channels.plate) {
    PlateTelemetry p;
    p.header.stamp = stamp;
    p.first_sample = first;
    p.phase.resize(n);
    p.work.resize(n);
    for (std::size_t k = 0; k < n; ++k) p.phase[k] = samples[k].plate_phase, p.work[k] = samples[k].plate_work;
    b.plate = std::move(p);
  }
  return b;
}

}  // namespace granular_langevin::ros_wrappers
