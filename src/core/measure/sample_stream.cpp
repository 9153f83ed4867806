#include "granular_langevin/core/measure/sample_stream.hpp"

#include <algorithm>
#include <cmath>
#include <iomanip>
#include <sstream>

#include "granular_langevin/core/engine/engine1d.hpp"
#include "granular_langevin/core/engine/engine2d.hpp"
#include "granular_langevin/core/engine/engine3d.hpp"
#include "granular_langevin/core/platform/memory_limit.hpp"

namespace granular_langevin::core {

// Type erasure over the two engines: the stream is read once per sample, so a virtual call
// costs nothing next to the events between samples.
class SampleStream::Engine {
 public:
  virtual ~Engine() = default;
  virtual bool advance_to(double t) = 0;
  virtual void watch(const std::atomic<bool>* a, const std::atomic<bool>* b) = 0;
  virtual void start_averaging() = 0;
  // Samples at t0 + k dt for k = first .. first + count - 1 (fewer if the engine stops); one
  // virtual call per batch, so the per-sample work inlines into the engine's own loop.
  virtual std::size_t produce(double t0, double dt, std::uint64_t first, std::size_t count,
                              std::vector<Sample>& out) = 0;
  virtual Sample current() = 0;  // the state at the engine's time (sample() between samples)
  virtual double time() const = 0;
  virtual long long events() const = 0;
  virtual long long collisions() const = 0;
  virtual bool collapsed() const = 0;
  virtual double recent_events_per_free_time() const = 0;
  virtual StopReason stop_reason() const = 0;
  virtual double energy_residual() = 0;
  virtual ParticleStates particles() const = 0;
  virtual ComMoments moments() = 0;
  virtual Tallies tallies() = 0;
  virtual double z_shift() const = 0;
  virtual double Z() const = 0;
  virtual double V() const = 0;
  virtual double plate_phase() const = 0;
  virtual double min_gap() const = 0;
  virtual double min_wall_clearance() const = 0;
  virtual double max_height() const = 0;
};

namespace {

template <class E>
class EngineOf final : public SampleStream::Engine {
 public:
  // Without exact_integrals the samples are the stream's whole output: the integrals are off.
  EngineOf(const Scene& s, bool exact_integrals) : e_(s), N_(double(s.N)) { e_.keep_moments(exact_integrals); }
  bool advance_to(double t) override { return e_.advance_to(t); }
  void watch(const std::atomic<bool>* a, const std::atomic<bool>* b) override { e_.watch(a, b); }
  void start_averaging() override { e_.start_averaging(); }
  std::size_t produce(double t0, double dt, std::uint64_t first, std::size_t count, std::vector<Sample>& out) override {
    std::size_t n = 0;
    for (; n < count; ++n) {
      // t_k from the index, not by accumulation: no drift over 1e9 samples.
      const double t = t0 + double(first + n) * dt;
      if (!e_.advance_to(t)) break;
      out.push_back(sample());
      out.back().t = t;
    }
    return n;
  }
  Sample current() override { return sample(); }
  Sample sample() {
    Sample s;
    s.t = e_.time();
    s.Z = e_.Z();
    s.V_z = e_.V();
    s.E_K = e_.K() / N_;
    if constexpr (E::kDimension >= 2) s.E_K_x = e_.K_x() / N_;  // no x in 1D; x and y in 3D
    if (e_.plate()) {
      s.plate_phase = e_.plate_phase();
      s.plate_work = e_.wall_work();
    }
    return s;
  }
  double time() const override { return e_.time(); }
  long long events() const override { return e_.events(); }
  long long collisions() const override { return e_.collisions(); }
  bool collapsed() const override { return e_.collapsed(); }
  double recent_events_per_free_time() const override { return e_.recent_events_per_free_time(); }
  StopReason stop_reason() const override { return e_.stop_reason(); }
  double energy_residual() override { return e_.energy_residual(); }
  ComMoments moments() override { return e_.moments(); }
  Tallies tallies() override { return e_.tallies(); }
  double z_shift() const override { return e_.z_shift(); }
  double Z() const override { return e_.Z(); }
  double V() const override { return e_.V(); }
  double plate_phase() const override { return e_.plate_phase(); }
  double min_gap() const override { return e_.min_gap(); }
  double min_wall_clearance() const override { return e_.min_wall_clearance(); }
  double max_height() const override { return e_.max_height(); }
  ParticleStates particles() const override {
    ParticleStates p;
    p.t = e_.time();
    const long n = e_.N();
    p.z.resize(n);
    p.v_z.resize(n);
    for (long i = 0; i < n; ++i) p.z[i] = e_.z(i), p.v_z[i] = e_.vz(i);
    if constexpr (E::kDimension >= 2) {  // no x in 1D
      p.x.resize(n);
      p.v_x.resize(n);
      for (long i = 0; i < n; ++i) p.x[i] = e_.x(i), p.v_x[i] = e_.vx(i);
    }
    if constexpr (E::kDimension == 3) {
      p.y.resize(n);
      p.v_y.resize(n);
      for (long i = 0; i < n; ++i) p.y[i] = e_.y(i), p.v_y[i] = e_.vy(i);
    }
    return p;
  }

 private:
  mutable E e_;  // reading tallies credits a ride in progress (1D), which is not a change of state
  double N_;
};

}  // namespace

double SampleStream::default_interval(const Scene& s) {
  // 8 phase-locked samples per plate period (docs/physics.md §3.2's minimum): more moved no
  // estimate beyond its error, and cost the engine twice the streaming (docs/performance.md).
  if (s.boundary.type == BoundaryType::VibratingPlate) return s.boundary.period() / 8.0;
  const double c = std::sqrt(s.dimension * s.initial_temperature / s.mass);
  return c / s.gravity / 20.0;
}

double SampleStream::interval_of(const Scene& s) {
  return s.sample_interval > 0.0 ? s.sample_interval : default_interval(s);
}

std::uint64_t SampleStream::samples_of(const Scene& s) {
  const double samples = std::floor(s.duration / interval_of(s) * (1.0 + 1e-15)) + 1.0;
  if (!(samples <= kMaxSamples)) {
    // A double past 2^64 cast to an integer is undefined (it came out as one sample).
    std::ostringstream os;
    os << "scene: 'duration' = " << s.duration << " at a sample interval of " << interval_of(s) << " streams "
       << samples << " samples; a stream holds at most " << kMaxSamples
       << " (a shorter duration or a longer 'sample_interval')";
    throw SceneError(os.str());
  }
  return static_cast<std::uint64_t>(samples);
}

void SampleStream::require_memory(const Scene& s, int copies) {
  const double each = s.dimension == 3   ? Engine3D::kBytesPerParticle
                      : s.dimension == 2 ? Engine2D::kBytesPerParticle
                                         : Engine1D::kBytesPerParticle;
  const char* what = s.dimension == 3   ? Engine3D::kParticles
                     : s.dimension == 2 ? Engine2D::kParticles
                                        : Engine1D::kParticles;
  if (copies <= 1) return core::require_memory(s.N, each, what);
  try {
    core::require_memory(s.N, each, what, core::memory_limit_bytes() / double(copies));
  } catch (const SceneError& e) {  // the range is then each replica's share
    throw SceneError(std::string(e.what()) + ", for each of the " + std::to_string(copies) +
                     " replicas that run at once (fewer threads or replicas make room)");
  }
}

SampleStream::SampleStream(const Scene& scene, const std::atomic<bool>* stop, bool exact_integrals) : scene_(scene) {
  if (scene.boundary.type == BoundaryType::PeriodicBox)
    throw SceneError(
        "'boundary.type' = 'periodic_box' has no centre of mass to stream or analyse: `simulate "
        "SCENE.yaml` runs it and reports its pressure and collision rate");
  interval_ = interval_of(scene);
  // A stream too long to count is refused before the engine; a batch run (exact integrals, its
  // samples passed unread) counts none, so its duration is the scene's to choose.
  last_ = exact_integrals
              ? static_cast<std::uint64_t>(std::min(std::floor(scene.duration / interval_) + 1.0, kMaxSamples)) - 1
              : samples_of(scene) - 1;
  if (scene.dimension == 3)
    engine_ = std::make_unique<EngineOf<Engine3D>>(scene, exact_integrals);
  else if (scene.dimension == 2)
    engine_ = std::make_unique<EngineOf<Engine2D>>(scene, exact_integrals);
  else
    engine_ = std::make_unique<EngineOf<Engine1D>>(scene, exact_integrals);
  channels_.horizontal = scene.dimension >= 2;
  channels_.plate = scene.boundary.type == BoundaryType::VibratingPlate;
  // The engine sees a stop request within a few thousand events, however slowly time moves.
  engine_->watch(stop, nullptr);
  if (!engine_->advance_to(scene.warmup) && stop && stop->load()) {
    interrupted_ = true;
    return;
  }
  engine_->watch(nullptr, nullptr);
  engine_->start_averaging();
  block_E_K_.assign(std::size_t(std::max(1, scene.blocks)), 0.0);
  block_Z_ = block_E_K_;
}

std::uint64_t SampleStream::block_first(int b) const {
  const double total = double(last_) + 1.0, B = double(block_E_K_.size());
  return static_cast<std::uint64_t>(std::ceil(double(b) * total / B));
}

SampleStream::~SampleStream() = default;
SampleStream::SampleStream(SampleStream&&) noexcept = default;
SampleStream& SampleStream::operator=(SampleStream&&) noexcept = default;

bool SampleStream::done() const { return interrupted_ || next_ > last_ || engine_->stop_reason() != StopReason::None; }

std::size_t SampleStream::produce(std::size_t max_samples, std::vector<Sample>& out) {
  if (done()) return 0;
  const std::size_t count = static_cast<std::size_t>(std::min<std::uint64_t>(max_samples, last_ + 1 - next_));
  out.reserve(out.size() + count);
  const std::size_t n = engine_->produce(scene_.warmup, interval_, next_, count, out);
  // Into the averaging blocks, for the steady-state test; indices map to blocks as the run's.
  const double per_sample = double(block_E_K_.size()) / (double(last_) + 1.0);
  for (std::size_t i = out.size() - n; i < out.size(); ++i, ++next_) {
    const auto b = std::min(block_E_K_.size() - 1, static_cast<std::size_t>(double(next_) * per_sample));
    block_E_K_[b] += out[i].E_K, block_Z_[b] += out[i].Z;
  }
  return n;
}

void SampleStream::watch(const std::atomic<bool>* a, const std::atomic<bool>* b) { engine_->watch(a, b); }

bool SampleStream::advance_to(double t) {
  if (done()) return false;
  // Never past the next sample's time: the engine's clock does not go back for it.
  const double next = scene_.warmup + double(next_) * interval_;
  return engine_->advance_to(std::min(t, next));
}

Sample SampleStream::current() const { return engine_->current(); }

bool SampleStream::run_to(double t) {
  if (interrupted_ || engine_->stop_reason() != StopReason::None) return false;
  const bool running = engine_->advance_to(t);
  next_ += samples_due_by(engine_->time());  // passed unread
  return running;
}

ComMoments SampleStream::moments() { return engine_->moments(); }
Tallies SampleStream::tallies() { return engine_->tallies(); }
double SampleStream::z_shift() const { return engine_->z_shift(); }
double SampleStream::Z() const { return engine_->Z(); }
double SampleStream::V() const { return engine_->V(); }
double SampleStream::plate_phase() const { return engine_->plate_phase(); }
double SampleStream::min_gap() const { return engine_->min_gap(); }
double SampleStream::min_wall_clearance() const { return engine_->min_wall_clearance(); }
double SampleStream::max_height() const { return engine_->max_height(); }

std::uint64_t SampleStream::samples_due_by(double t) const {
  if (!(t >= scene_.warmup)) return 0;
  const double k = std::floor((t - scene_.warmup) / interval_) + 1.0;  // samples with t_k <= t
  const double due = std::min(k, double(last_) + 1.0) - double(next_);
  return due > 0.0 ? static_cast<std::uint64_t>(due) : 0;
}

double SampleStream::time() const { return engine_->time(); }
long long SampleStream::events() const { return engine_->events(); }
long long SampleStream::collisions() const { return engine_->collisions(); }
bool SampleStream::collapsed() const { return engine_->collapsed(); }
double SampleStream::recent_events_per_free_time() const { return engine_->recent_events_per_free_time(); }
StopReason SampleStream::stop_reason() const { return engine_->stop_reason(); }
double SampleStream::energy_residual() const { return engine_->energy_residual(); }
ParticleStates SampleStream::particles() const { return engine_->particles(); }

namespace {
// The remedy both notes point to (docs/physics.md §7), off by default because it changes the physics.
constexpr const char* kTCModel = "the TC model (scene key tc, e.g. 1e-4)";
}  // namespace

std::string early_stop_note(StopReason stop_reason, double t, const Scene& scene, const std::string& what) {
  if (stop_reason == StopReason::None) return {};
  std::ostringstream note;
  note << "stopped early (" << to_string(stop_reason) << ") at t = " << t << " of " << scene.warmup + scene.duration
       << " (warmup " << scene.warmup << " + duration " << scene.duration << "): " << what;
  if (stop_reason == StopReason::ResolutionLost)
    note << "; a particle was headed above " << kResolvedHeight << " d, where " << kBeyondResolvedHeight
         << " (see max_height)";
  if (stop_reason == StopReason::Collapsed) {
    note << "; inelastic collapse (docs/physics.md, section 7): events piled up at one instant, or a "
            "cluster ground to a halt with impacts drained of relative speed (below "
         << CollapseDetector::kDrainedSpeed << " c), and the paper excluded such runs";
    if (scene.tc > 0.0)
      note << "; the TC model at tc = " << scene.tc << " did not prevent it (a larger tc may)";
    else
      note << "; " << kTCModel << " keeps them going";
  }
  return note.str();
}

std::string early_stop_note(const SampleStream& stream) {
  return early_stop_note(stream.stop_reason(), stream.time(), stream.scene(),
                         std::to_string(stream.next_index()) + " of " + std::to_string(stream.last_index() + 1) +
                             " samples were produced, every one of them streamed");
}

std::string jammed_note(double rate, const Scene& scene, bool collapsed) {
  if (!(rate > kJammedRate) || collapsed) return "";
  std::ostringstream os;
  os << std::setprecision(3) << "nearly jammed: lately " << rate
     << " events per disk per free-flight time d / c (a hard-disk fluid makes 1-100): the engine "
        "times every rattle of disks resting on one another, so the run crawls; ";
  if (scene.tc > 0.0)
    os << "a larger tc than " << scene.tc << " lets more such contacts go elastic";
  else
    os << kTCModel << " lets such contacts go elastic";
  return os.str();
}

std::string jammed_note(const SampleStream& stream) {
  return jammed_note(stream.recent_events_per_free_time(), stream.scene(), stream.collapsed());
}

SteadyState SampleStream::steady() const {
  SteadyInput in;
  const int B = static_cast<int>(block_E_K_.size());
  in.block_time = (double(last_) + 1.0) * interval_ / B;
  in.warmup = scene_.warmup;
  for (int b = 0; b < B && block_first(b + 1) <= next_; ++b) {  // the blocks filled
    const double n = double(block_first(b + 1) - block_first(b));
    if (n == 0.0) continue;
    in.E_K.push_back(block_E_K_[std::size_t(b)] / n), in.Z.push_back(block_Z_[std::size_t(b)] / n);
  }
  if (!in.E_K.empty()) {
    double E_K = 0.0;
    for (const double e : in.E_K) E_K += e / double(in.E_K.size());
    in.gas_time = std::sqrt(2.0 * E_K / scene_.mass) / scene_.gravity;  // c/g
  }
  return steady_state(in);
}

StreamEnd stream_end(const SampleStream& s, const std::string& cut_off) {
  StreamEnd e;
  e.stop_reason = s.stop_reason() != StopReason::None || cut_off.empty() ? to_string(s.stop_reason()) : cut_off;
  e.collapsed = s.collapsed();
  e.samples = s.next_index();
  e.complete = e.samples == s.last_index() + 1;
  e.time = s.time();
  e.note = early_stop_note(s);
  if (e.note.empty() && !e.complete)
    e.note = "cut off (" + e.stop_reason + ") after " + std::to_string(e.samples) + " of " +
             std::to_string(s.last_index() + 1) + " samples";
  e.steady = s.steady();
  return e;
}

std::string collapse_refusal(const StreamEnd& end, const std::string& option) {
  if (!end.collapsed) return "";
  std::ostringstream os;
  os << "the stream ended in inelastic collapse at t = " << end.time << " after " << end.samples
     << " samples: its last stretch is a cluster collapsing, not the gas the fit models, so it is not "
        "analysed; "
     << option
     << " analyses the samples before the collapse (the steady-state test "
        "then says whether they are a steady state)";
  return os.str();
}

StreamSummary stream_summary(const SampleStream& stream, double wall_seconds) {
  StreamSummary s;
  s.scene = stream.scene();
  s.samples = stream.next_index();
  s.sample_interval = stream.interval();
  s.sim_time = stream.time();
  s.events = stream.events();
  s.collisions = stream.collisions();
  s.wall_seconds = wall_seconds;
  s.collapsed = stream.collapsed();
  s.events_per_free_time = stream.recent_events_per_free_time();
  s.stop_reason = stream.stop_reason();
  s.energy_residual = stream.energy_residual();
  s.steady = stream.steady();
  return s;
}

nlohmann::json to_json(const StreamSummary& s) {
  nlohmann::json j;
  j["dimension"] = s.scene.dimension;
  j["N"] = s.scene.N;
  j["boundary"] = to_string(s.scene.boundary.type);
  j["seed"] = s.scene.seed;
  j["samples"] = s.samples;
  j["sample_interval"] = s.sample_interval;
  j["sim_time"] = s.sim_time;
  j["events"] = s.events;
  j["collisions"] = s.collisions;
  j["wall_seconds"] = s.wall_seconds;
  j["events_per_wall_second"] = s.wall_seconds > 0.0 ? double(s.events) / s.wall_seconds : 0.0;
  j["collapsed"] = s.collapsed;
  if (s.scene.dimension >= 2) j["events_per_free_time"] = s.events_per_free_time;
  j["stop_reason"] = to_string(s.stop_reason);
  j["energy_residual"] = s.energy_residual;
  put_steady_state(j, s.steady);
  return j;
}

}  // namespace granular_langevin::core
