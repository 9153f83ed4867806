// K replicas of one scene streaming at once, each engine on its own thread and every replica
// alike: the caller sets the simulated time due (a Pacer's) and the pause, each thread produces
// the samples due by then, moves its engine's clock on to that time between samples, and hands
// every full or late batch to the sink on its own thread. Other threads read a replica through
// its snapshot, and the lead's particles through a request that its thread answers.
// ROS-free: the simulator node moves the sink's batches onto topics; the gtests drive it bare.
#pragma once

#include <atomic>
#include <chrono>
#include <cstdint>
#include <functional>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include "granular_langevin/core/measure/sample_stream.hpp"
#include "granular_langevin/core/platform/thread_usage.hpp"

namespace granular_langevin::core {

class ReplicaSet {
 public:
  using Streams = std::vector<std::unique_ptr<SampleStream>>;
  // Replica k of `scene` (seed replica_seed(scene.seed, k)) from its warm-up, all K built at
  // once on the usable cores; `stop` turning true ends the warm-ups (the streams are then done).
  static Streams warm_up(const Scene& scene, int replicas, const std::atomic<bool>* stop);

  struct Batching {
    std::size_t samples = 1024;  // a batch goes out when it holds this many ...
    double latency = 0.05;       // ... or is this old [wall s], or its stream is done
  };
  // Called on replica k's thread with its batch (first: the stream index of batch[0]); must leave
  // the batch empty (BatchPipe::push does), and never throw (an exception ends that replica).
  using Sink = std::function<void(int k, std::vector<Sample>& batch, std::uint64_t first)>;

  // What another thread knows of a replica: counts every loop, the audit and the steady-state
  // test every few wall milliseconds.
  struct Snapshot {
    std::uint64_t samples = 0;  // made so far (the stream's next index)
    long long events = 0;
    double time = 0.0;  // simulated time the engine has reached [time]
    Sample last;        // the newest sample, or the state at `time` when caught up
    bool done = false, collapsed = false;
    double energy_residual = 0.0;
    double events_per_free_time = 0.0;  // 2D's jam measure; 0 in 1D
    std::string jammed_note;            // "" unless nearly jammed
    SteadyState steady;
    std::string error;  // why its thread stopped early ("" unless an exception ended it)
    ThreadUsage usage;  // its engine thread's CPU and switches, over every start() of this set
  };

  // `stop` (optional) ends every thread, as stop() does, when it turns true (a signal).
  ReplicaSet(Streams streams, Batching batching, Sink sink, const std::atomic<bool>* stop = nullptr);
  ~ReplicaSet();  // stop()
  ReplicaSet(const ReplicaSet&) = delete;
  ReplicaSet& operator=(const ReplicaSet&) = delete;

  void start();  // one thread per replica not done
  // Asks every thread to stop and joins them; each hands its partial batch to the sink first.
  void stop();
  bool running() const { return running_; }

  void pace(double due, bool paced);  // the simulated time due [time]; unpaced: as fast as possible
  void pause(bool paused);            // paused threads make nothing, and answer particle requests

  int size() const { return int(replicas_.size()); }
  Snapshot snapshot(int k) const;
  double time(int k) const;  // the snapshot's time alone: the clock reads it every wall millisecond
  std::uint64_t total_samples() const;
  long long total_events() const;
  bool all_done() const;
  bool any_collapsed() const;
  // The stream itself: only while stopped (its thread gone), or before start().
  SampleStream& stream(int k);
  const SampleStream& stream(int k) const;

  // The lead's particle states: asks its thread for them and returns those it answered since the
  // last call, if any (one loop late); read directly while stopped or done.
  std::optional<ParticleStates> lead_particles();

 private:
  using Clock = std::chrono::steady_clock;
  struct Replica {
    int index = 0;
    std::unique_ptr<SampleStream> stream;
    std::vector<Sample> batch;
    std::uint64_t batch_first = 0;
    Sample last;
    std::size_t loop_chunk = 1;  // samples per loop, from the last loop's rate
    Clock::time_point last_batch;
    std::atomic<bool> done{false};   // its stream done, or its thread ended by an exception
    std::atomic<bool> alive{false};  // its thread runs: the stream is the thread's
    mutable std::mutex mutex;        // guards snapshot and the particle answer
    Snapshot snapshot;
    std::atomic<bool> particles_asked{false};
    std::optional<ParticleStates> particles;
    std::thread thread;
  };
  bool step(Replica& r);  // one loop's samples; true when paced and caught up
  void drive(Replica& r);
  void take_snapshot(Replica& r, bool full);
  void flush(Replica& r);
  void answer_particles(Replica& r);
  bool stopping() const { return stop_ || (external_stop_ && external_stop_->load()); }
  template <class T>
  T sum(T Snapshot::*field) const;  // over the replicas, without copying their snapshots

  Batching batching_;
  Sink sink_;
  const std::atomic<bool>* external_stop_;
  std::atomic<bool> stop_{false}, paused_{false}, paced_{false};
  std::atomic<double> due_{0.0};  // [time]
  bool running_ = false;
  std::vector<std::unique_ptr<Replica>> replicas_;
};

}  // namespace granular_langevin::core
