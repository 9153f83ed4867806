#include "granular_langevin/ros/telemetry.hpp"

#include <algorithm>
#include <cmath>
#include <complex>
#include <sstream>
#include <stdexcept>

namespace granular_langevin::ros_wrappers {

TelemetryBatch to_messages(const std::vector<core::Sample>& samples, std::uint64_t first, double interval,
                           core::SampleChannels channels) {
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

core::Scene scene_from_message(const SceneInfo& msg) { return core::load_scene_yaml(msg.yaml, "scene message"); }

StreamEnd stream_end_message(const core::StreamEnd& e) {
  StreamEnd m;
  m.header.stamp = ros::Time(std::min(e.time, kMaxRosTime));
  m.stop_reason = e.stop_reason;
  m.collapsed = e.collapsed;
  m.complete = e.complete;
  m.samples = e.samples;
  m.note = e.note;
  m.steady = static_cast<int8_t>(core::steady_code(e.steady));
  m.steady_note = e.steady.note;
  return m;
}

core::StreamEnd stream_end_from_message(const StreamEnd& m) {
  core::StreamEnd e;
  e.stop_reason = m.stop_reason;
  e.collapsed = m.collapsed;
  e.complete = m.complete;
  e.samples = m.samples;
  e.time = m.header.stamp.toSec();
  e.note = m.note;
  if (m.steady >= 0) e.steady.steady = m.steady == 1;
  e.steady.note = m.steady_note;
  return e;
}

namespace {
void check_finite(const std::vector<double>& x, const char* field, std::size_t n) {
  if (x.size() != n)
    throw std::invalid_argument(std::string(field) + ": " + std::to_string(x.size()) + " values where the batch has " +
                                std::to_string(n));
  for (std::size_t k = 0; k < x.size(); ++k)
    if (!std::isfinite(x[k]))
      throw std::invalid_argument(std::string(field) + "[" + std::to_string(k) + "] is not finite");
}

[[noreturn]] void reject(const char* field, std::size_t k, const char* what, double value) {
  std::ostringstream os;
  os << field << "[" << k << "] = " << value << ": " << what;
  throw std::invalid_argument(os.str());
}

bool scene_known(const analysis::SampleRecord& record) { return record.scene().N > 0; }

// Time of sample `index` as the stream computes it (SampleStream::produce).
double sample_time(const core::Scene& scene, std::uint64_t index) {
  return scene.warmup + double(index) * core::SampleStream::interval_of(scene);
}

// Indices and times that a stream of this scene can have: a batch whose header was damaged (or
// forged) would otherwise be taken for a gap, or stamp times ROS cannot represent.
void check_indices(const analysis::SampleRecord& record, std::uint64_t first, std::size_t n, const char* topic) {
  if (double(first) + double(n) > core::SampleStream::kMaxSamples)
    throw std::invalid_argument(std::string(topic) + ".first_sample = " + std::to_string(first) +
                                " is beyond any stream (at most 2^53 samples)");
  if (!scene_known(record)) return;
  const double t_end = sample_time(record.scene(), first + n);
  if (!(t_end < kMaxRosTime))
    throw std::invalid_argument(std::string(topic) + ".first_sample = " + std::to_string(first) +
                                ": its samples would lie past t = " + std::to_string(kMaxRosTime));
}

}  // namespace

void require_ros_time(const core::Scene& scene) {
  if (scene.warmup + scene.duration < kMaxRosTime) return;
  std::ostringstream os;
  os << "scene: 'warmup' + 'duration' = " << scene.warmup + scene.duration
     << " is past what ROS time stamps hold; allowed up to " << kMaxRosTime
     << " for a stream (in the scene's time unit; `simulate` without --bag has no such limit)";
  throw core::SceneError(os.str());
}

void feed(analysis::SampleRecord& record, const ComTelemetry& m) {
  const std::size_t n = m.Z.size();
  check_finite(m.Z, "telemetry/com.Z", n);
  check_finite(m.V_z, "telemetry/com.V_z", n);
  check_finite(m.E_K, "telemetry/com.E_K", n);
  if (!(m.sample_interval > 0.0) || !std::isfinite(m.sample_interval))
    throw std::invalid_argument("telemetry/com.sample_interval must be > 0");
  if (!std::isfinite(m.t_first)) throw std::invalid_argument("telemetry/com.t_first is not finite");
  check_indices(record, m.first_sample, n, "telemetry/com");
  if (scene_known(record)) {
    // What every sample of this scene obeys; a damaged stretch of a bag breaks it.
    const core::Scene& s = record.scene();
    const double dt = core::SampleStream::interval_of(s);
    if (std::abs(m.sample_interval - dt) > 1e-12 * dt)
      reject("telemetry/com.sample_interval", 0, "differs from the scene's sample interval", m.sample_interval);
    const double t0 = sample_time(s, m.first_sample);
    if (std::abs(m.t_first - t0) > 1e-9 * std::max(1.0, std::abs(t0)))
      reject("telemetry/com.t_first", 0, "is not the time of its first_sample in this scene", m.t_first);
    const bool plate = s.boundary.type == core::BoundaryType::VibratingPlate;
    const double tolerance = 1e-6 * (s.diameter + s.boundary.amplitude);  // round-off of heights
    // The plate's sin(omega t) by rotation from the batch's first sample (a sin a sample was a
    // twelfth of analyze_bag's time); the rotations' round-off over a batch is far below the
    // tolerance.
    std::complex<double> drive = std::polar(1.0, s.boundary.omega * m.t_first);
    const std::complex<double> turn = std::polar(1.0, s.boundary.omega * m.sample_interval);
    for (std::size_t k = 0; k < n; ++k) {
      // Every particle centre is d/2 above the bottom (the plate's z0(t) = A0 sin(omega t)).
      if (m.Z[k] < s.boundary.amplitude + 0.5 * s.diameter) {  // else above the plate's top
        const double bottom = plate ? s.boundary.amplitude * drive.imag() : 0.0;
        if (m.Z[k] < bottom + 0.5 * s.diameter - tolerance)
          reject("telemetry/com.Z", k, "lies below the bottom + d/2", m.Z[k]);
      }
      // The COM's kinetic energy, m V_z^2 / 2 per particle, is part of E_K.
      if (m.E_K[k] < 0.5 * s.mass * m.V_z[k] * m.V_z[k] * (1.0 - 1e-9))
        reject("telemetry/com.E_K", k, "is below m V_z^2 / 2 (the COM's own share)", m.E_K[k]);
      if (plate) drive *= turn;  // to the next sample's phase
    }
  } else {
    for (std::size_t k = 0; k < n; ++k)
      if (m.E_K[k] < 0.0) reject("telemetry/com.E_K", k, "is negative", m.E_K[k]);
  }
  record.append_com(m.first_sample, m.t_first, m.sample_interval, m.Z, m.V_z, m.E_K, m.header.stamp.toSec());
}

void feed(analysis::SampleRecord& record, const PlateTelemetry& m) {
  const std::size_t n = m.phase.size();
  check_finite(m.phase, "telemetry/plate.phase", n);
  check_finite(m.work, "telemetry/plate.work", n);
  check_indices(record, m.first_sample, n, "telemetry/plate");
  if (scene_known(record) && record.scene().boundary.type == core::BoundaryType::VibratingPlate) {
    const core::Scene& s = record.scene();
    // The phase is omega t mod 2 pi at the sample's time, up to the round-off of omega t. The
    // expected phase steps by omega dt from the batch's first (one fmod a batch, not one a
    // sample: the per-sample fmod and remainder were a fifth of analyze_bag's time); the steps'
    // round-off over a batch is far below the tolerance.
    const double two_pi = 2.0 * M_PI, step = std::fmod(s.boundary.omega * core::SampleStream::interval_of(s), two_pi);
    double expected = std::fmod(s.boundary.omega * sample_time(s, m.first_sample), two_pi);
    for (std::size_t k = 0; k < n; ++k, expected += step) {
      if (expected >= two_pi) expected -= two_pi;
      double off = m.phase[k] - expected;
      off -= off > M_PI ? two_pi : off < -M_PI ? -two_pi : 0.0;
      if (!(m.phase[k] >= 0.0 && m.phase[k] <= two_pi) || std::abs(off) > 1e-6)
        reject("telemetry/plate.phase", k, "is not omega t mod 2 pi at its sample's time", m.phase[k]);
    }
  }
  record.append_plate(m.first_sample, m.phase, m.work);
}

void feed(analysis::SampleRecord& record, const HorizontalTelemetry& m) {
  const std::size_t n = m.E_K_x.size();
  check_finite(m.E_K_x, "telemetry/horizontal.E_K_x", n);
  check_indices(record, m.first_sample, n, "telemetry/horizontal");
  for (std::size_t k = 0; k < n; ++k)
    if (m.E_K_x[k] < 0.0) reject("telemetry/horizontal.E_K_x", k, "is negative", m.E_K_x[k]);
  record.append_horizontal(m.first_sample, m.E_K_x);
}

}  // namespace granular_langevin::ros_wrappers
