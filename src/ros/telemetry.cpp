#include "granular_langevin/ros/telemetry.hpp"

#include <cmath>
#include <stdexcept>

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

SceneInfo scene_message(const core::Scene& scene, double sample_interval) {
  SceneInfo m;
  m.yaml = core::scene_to_yaml(scene);
  m.dimension = static_cast<uint8_t>(scene.dimension);
  m.N = static_cast<uint32_t>(scene.N);
  m.restitution = scene.restitution;
  m.sample_interval = sample_interval;
  return m;
}

core::Scene scene_from_message(const SceneInfo& msg) {
  return core::load_scene_yaml(msg.yaml, "scene message");
}

namespace {
void check_finite(const std::vector<double>& x, const char* field, std::size_t n) {
  if (x.size() != n)
    throw std::invalid_argument(std::string(field) + ": " + std::to_string(x.size()) +
                                " values where the batch has " + std::to_string(n));
  for (std::size_t k = 0; k < x.size(); ++k)
    if (!std::isfinite(x[k]))
      throw std::invalid_argument(std::string(field) + "[" + std::to_string(k) + "] is not finite");
}
}  // namespace

void feed(analysis::SampleRecord& record, const ComTelemetry& m) {
  check_finite(m.Z, "telemetry/com.Z", m.Z.size());
  check_finite(m.V_z, "telemetry/com.V_z", m.Z.size());
  check_finite(m.E_K, "telemetry/com.E_K", m.Z.size());
  if (!(m.sample_interval > 0.0) || !std::isfinite(m.sample_interval))
    throw std::invalid_argument("telemetry/com.sample_interval must be > 0");
  record.append_com(m.first_sample, m.t_first, m.sample_interval, m.Z, m.V_z, m.E_K);
}

void feed(analysis::SampleRecord& record, const PlateTelemetry& m) {
  check_finite(m.phase, "telemetry/plate.phase", m.phase.size());
  check_finite(m.work, "telemetry/plate.work", m.phase.size());
  record.append_plate(m.first_sample, m.phase, m.work);
}

void feed(analysis::SampleRecord& record, const HorizontalTelemetry& m) {
  check_finite(m.E_K_x, "telemetry/horizontal.E_K_x", m.E_K_x.size());
  record.append_horizontal(m.first_sample, m.E_K_x);
}

}  // namespace granular_langevin::ros_wrappers
