#include "granular_langevin/core/live/replica_set.hpp"

#include <algorithm>

#include "granular_langevin/core/measure/replicas.hpp"

namespace granular_langevin::core {

namespace {
// Samples produced between two looks at the pace, the pause and the snapshot: about kLoopSlice
// of wall time at the rate the stream last ran, at most kProduceChunk, so that a loop stays short
// however slow the scene (a slow 2D scene streams ~170 samples a wall second).
constexpr std::size_t kProduceChunk = 4096;
constexpr double kLoopSlice = 0.01;  // [wall s]
// The audit in a full snapshot is a sum over the particles: not for every loop.
constexpr std::chrono::milliseconds kFullSnapshotPeriod{10};
constexpr std::chrono::milliseconds kPausedSleep{10};
constexpr std::chrono::microseconds kCaughtUpSleep{1000};  // nothing is due before the next wall millisecond
}  // namespace

ReplicaSet::Streams ReplicaSet::warm_up(const Scene& scene, int replicas, const std::atomic<bool>* stop) {
  Streams streams(static_cast<std::size_t>(replicas));
  for_each_replica(replicas, default_replica_threads(replicas), [&](int k) {
    Scene s = scene;
    s.seed = replica_seed(scene.seed, k);
    streams[std::size_t(k)] = std::make_unique<SampleStream>(s, stop);
  });
  return streams;
}

ReplicaSet::ReplicaSet(Streams streams, Batching batching, Sink sink, const std::atomic<bool>* stop)
    : batching_(batching), sink_(std::move(sink)), external_stop_(stop) {
  batching_.samples = std::max<std::size_t>(1, batching_.samples);
  for (std::size_t k = 0; k < streams.size(); ++k) {
    auto r = std::make_unique<Replica>();
    r->index = int(k);
    r->stream = std::move(streams[k]);
    r->last = r->stream->current();
    r->done = r->stream->done();
    take_snapshot(*r, true);
    replicas_.push_back(std::move(r));
  }
}

ReplicaSet::~ReplicaSet() { stop(); }

void ReplicaSet::start() {
  if (running_) return;
  stop_ = false;
  running_ = true;
  for (auto& r : replicas_) {
    if (r->done) continue;
    r->last_batch = Clock::now();
    r->alive = true;
    r->stream->watch(&stop_, external_stop_);  // a stop ends even a sample that takes long to come
    r->thread = std::thread([this, &r] { drive(*r); });
  }
}

void ReplicaSet::stop() {
  stop_ = true;
  for (auto& r : replicas_) {
    if (r->thread.joinable()) r->thread.join();
    r->stream->watch(nullptr);
  }
  running_ = false;
}

void ReplicaSet::pace(double due, bool paced) {
  due_ = due;
  paced_ = paced;
}

void ReplicaSet::pause(bool paused) { paused_ = paused; }

bool ReplicaSet::step(Replica& r) {
  SampleStream& stream = *r.stream;
  const double due = due_.load();
  const bool paced = paced_.load();
  std::size_t chunk = std::min(batching_.samples - r.batch.size(), r.loop_chunk);
  // Paced: the samples due by now, and the engine's clock moved on to `due` between them, so
  // that the snapshot's time and state move at the wall rate however far apart the samples are.
  if (paced) chunk = static_cast<std::size_t>(std::min<std::uint64_t>(chunk, stream.samples_due_by(due)));
  if (r.batch.empty()) r.batch_first = stream.next_index();
  const auto t0 = Clock::now();
  const std::size_t made = chunk > 0 ? stream.produce(chunk, r.batch) : 0;
  const double took = std::chrono::duration<double>(Clock::now() - t0).count();
  if (made > 0 && took > 0.0)
    r.loop_chunk = static_cast<std::size_t>(std::clamp(double(made) / took * kLoopSlice, 1.0, double(kProduceChunk)));
  if (!r.batch.empty()) r.last = r.batch.back();
  const bool caught_up = paced && stream.samples_due_by(due) == 0;
  if (caught_up && !stream.done()) {
    stream.advance_to(due);
    r.last = stream.current();
  }
  const double age = std::chrono::duration<double>(Clock::now() - r.last_batch).count();
  if (r.batch.size() >= batching_.samples || age > batching_.latency || stream.done()) flush(r);
  return caught_up;
}

void ReplicaSet::flush(Replica& r) {
  r.last_batch = Clock::now();
  if (r.batch.empty()) return;
  sink_(r.index, r.batch, r.batch_first);
  r.batch.clear();  // the sink's contract; a sink that kept a copy leaves no double
}

void ReplicaSet::drive(Replica& r) {
  const ThreadUsage usage0 = this_thread_usage();
  std::string error;
  try {
    auto last_full = Clock::now();
    while (!stopping() && !r.stream->done()) {
      answer_particles(r);
      if (paused_) {
        std::this_thread::sleep_for(kPausedSleep);
        continue;
      }
      const bool caught_up = step(r);
      const bool full = Clock::now() - last_full >= kFullSnapshotPeriod;
      take_snapshot(r, full);
      if (full) last_full = Clock::now();
      if (caught_up) std::this_thread::sleep_for(kCaughtUpSleep);
    }
    flush(r);
  } catch (const std::exception& e) {  // the other replicas go on; this one ends here
    error = e.what();
  }
  take_snapshot(r, true);
  {
    const ThreadUsage used = this_thread_usage() - usage0;
    std::lock_guard<std::mutex> lock(r.mutex);
    r.snapshot.error = error;
    ThreadUsage& u = r.snapshot.usage;
    u.cpu_seconds += used.cpu_seconds;
    u.involuntary_switches += used.involuntary_switches;
    u.voluntary_switches += used.voluntary_switches;
  }
  r.done = r.stream->done() || !error.empty();
  r.alive = false;  // last: the stream is the caller's from here
}

void ReplicaSet::take_snapshot(Replica& r, bool full) {
  const SampleStream& s = *r.stream;
  Snapshot& snap = r.snapshot;
  std::lock_guard<std::mutex> lock(r.mutex);
  snap.samples = s.next_index();
  snap.events = s.events();
  snap.time = s.time();
  snap.last = r.last;
  snap.done = s.done();
  if (!full) return;
  snap.collapsed = s.collapsed();
  snap.energy_residual = s.energy_residual();
  snap.events_per_free_time = s.recent_events_per_free_time();
  snap.jammed_note = jammed_note(s);
  snap.steady = s.steady();
}

void ReplicaSet::answer_particles(Replica& r) {
  if (!r.particles_asked.exchange(false)) return;
  ParticleStates p = r.stream->particles();
  std::lock_guard<std::mutex> lock(r.mutex);
  r.particles = std::move(p);
}

std::optional<ParticleStates> ReplicaSet::lead_particles() {
  Replica& r = *replicas_.front();
  if (!r.alive) return r.stream->particles();
  r.particles_asked = true;
  std::lock_guard<std::mutex> lock(r.mutex);
  std::optional<ParticleStates> p = std::move(r.particles);
  r.particles.reset();
  return p;
}

ReplicaSet::Snapshot ReplicaSet::snapshot(int k) const {
  const Replica& r = *replicas_.at(std::size_t(k));
  std::lock_guard<std::mutex> lock(r.mutex);
  return r.snapshot;
}

double ReplicaSet::time(int k) const {
  const Replica& r = *replicas_.at(std::size_t(k));
  std::lock_guard<std::mutex> lock(r.mutex);
  return r.snapshot.time;
}

template <class T>
T ReplicaSet::sum(T Snapshot::*field) const {
  T n{};
  for (const auto& r : replicas_) {
    std::lock_guard<std::mutex> lock(r->mutex);
    n += r->snapshot.*field;
  }
  return n;
}

std::uint64_t ReplicaSet::total_samples() const { return sum(&Snapshot::samples); }

long long ReplicaSet::total_events() const { return sum(&Snapshot::events); }

bool ReplicaSet::all_done() const {
  for (const auto& r : replicas_)
    if (!r->done) return false;
  return true;
}

bool ReplicaSet::any_collapsed() const {
  for (const auto& r : replicas_) {
    std::lock_guard<std::mutex> lock(r->mutex);
    if (r->snapshot.collapsed) return true;
  }
  return false;
}

SampleStream& ReplicaSet::stream(int k) { return *replicas_.at(std::size_t(k))->stream; }
const SampleStream& ReplicaSet::stream(int k) const { return *replicas_.at(std::size_t(k))->stream; }

}  // namespace granular_langevin::core
