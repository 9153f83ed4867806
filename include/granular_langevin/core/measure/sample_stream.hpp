// The one stream of centre-of-mass samples that every consumer reads: the ROS publisher, the
// rosbag writer of `simulate --bag`, and the analyzer's estimators (docs/architecture.md §1). Sample k is the
// exact state at t_k = warmup + k * interval: the engine is advanced to t_k and read there, so
// the same scene and seed give the same samples whoever consumes them.
#pragma once

#include <nlohmann/json.hpp>

#include <atomic>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "granular_langevin/core/engine/engine_common.hpp"
#include "granular_langevin/core/measure/steady_state.hpp"
#include "granular_langevin/core/scene.hpp"

namespace granular_langevin::core {

struct Sample {
  double t = 0.0;            // simulated time [time]
  double Z = 0.0;            // COM height [length]
  double V_z = 0.0;          // COM vertical velocity [length/time]
  double E_K = 0.0;          // kinetic energy per particle, all components [energy]
  double E_K_x = 0.0;        // its horizontal part (2D scenes; 0 in 1D) [energy]
  double plate_phase = 0.0;  // omega t mod 2 pi (plate scenes) [rad]
  double plate_work = 0.0;   // plate work sum J v0 since the stream started (plate scenes) [energy]
};

// Which optional channels a scene's samples carry: leave out what the scene does not have.
struct SampleChannels {
  bool horizontal = false;  // 2D: E_K_x
  bool plate = false;       // plate phase and work
};

// Particle states at one instant; x and v_x stay empty in 1D.
struct ParticleStates {
  double t = 0.0;
  std::vector<double> x, z, v_x, v_z;
  std::vector<double> y, v_y;  // 3D only
};

class SampleStream {
 public:
  // Builds the scene's engine and runs its warm-up (the first sample is at t = warmup). A
  // `stop` that turns true during the warm-up ends it there: the stream is then done, with no
  // samples (interrupted_in_warmup()).
  // exact_integrals: the engine also keeps its exact event integrals of the COM (the batch
  // run's averages, run.hpp), read through the exact-integral accessors below; off, the
  // samples are the stream's whole output and the engine does not pay for them.
  explicit SampleStream(const Scene& scene, const std::atomic<bool>* stop = nullptr, bool exact_integrals = false);
  ~SampleStream();
  SampleStream(SampleStream&&) noexcept;
  SampleStream& operator=(SampleStream&&) noexcept;

  // Throws SceneError naming N when the scene's engine would not fit in memory (what the
  // engine checks on construction), so that a caller can refuse before it writes anything.
  // `copies` engines of the scene at once (replicas on their threads): each gets its share.
  static void require_memory(const Scene& scene, int copies = 1);
  static double default_interval(const Scene& scene);  // [time]
  static double interval_of(const Scene& scene);       // the scene's, or the default [time]
  // Samples a whole run streams; throws SceneError naming the duration past kMaxSamples.
  static std::uint64_t samples_of(const Scene& scene);
  // Sample indices are exact in a double up to here (the analysis scales them to times).
  static constexpr double kMaxSamples = 9007199254740992.0;  // 2^53

  const Scene& scene() const { return scene_; }
  SampleChannels channels() const { return channels_; }
  double interval() const { return interval_; }       // [time]
  std::uint64_t next_index() const { return next_; }  // index of the next sample
  std::uint64_t last_index() const { return last_; }  // index of the sample at warmup + duration
  bool done() const;                                  // every sample emitted, or the engine stopped (collapse, limits)
  bool interrupted_in_warmup() const { return interrupted_; }

  // Append up to max_samples consecutive samples to `out`; returns how many (fewer at the end or
  // when the engine stops).
  std::size_t produce(std::size_t max_samples, std::vector<Sample>& out);

  // Between samples (a paced stream): the engine's clock moved on to t, but never past the
  // next sample's time, and the state there read; the samples themselves are unchanged (the
  // engine's clock only moves between events). advance_to is false once the stream is done.
  bool advance_to(double t);
  // Flags (null: none) that end produce() and advance_to() early, within a few thousand events,
  // once either is true; the stream goes on from there at the next call (a thread's stop).
  void watch(const std::atomic<bool>* a, const std::atomic<bool>* b = nullptr);
  Sample current() const;
  std::uint64_t samples_due_by(double t) const;  // samples at times <= t not yet produced
  // A consumer of the exact integrals only (a batch run): the engine runs to t, the samples at
  // times <= t pass unread (they are not in steady(), whose blocks are the samples'). Stopping
  // or not at sample times changes no event. false once the engine stopped.
  bool run_to(double t);

  // The exact integrals and audit (a stream made with exact_integrals), as the engine has them:
  // moments and tallies since the warm-up, the moments' reference height, the COM now, the
  // plate phase, the smallest pair gap and wall clearance and the highest height seen.
  ComMoments moments();
  Tallies tallies();
  double z_shift() const;  // [length]
  double Z() const;        // [length]
  double V() const;        // [length/time]
  double plate_phase() const;
  double min_gap() const;             // [length]
  double min_wall_clearance() const;  // [length]
  double max_height() const;          // [length]

  double time() const;  // simulated time the engine has reached [time]
  long long events() const;
  long long collisions() const;
  bool collapsed() const;
  double recent_events_per_free_time() const;  // Engine2D's; 0 in 1D
  StopReason stop_reason() const;
  double energy_residual() const;
  ParticleStates particles() const;  // O(N): only when someone wants them
  // The steady-state test over the scene's averaging blocks the samples so far have filled.
  SteadyState steady() const;

  class Engine;  // the 1D or 2D engine behind one interface

 private:
  Scene scene_;
  std::unique_ptr<Engine> engine_;
  SampleChannels channels_;
  double interval_ = 0.0;
  std::uint64_t next_ = 0, last_ = 0;
  bool interrupted_ = false;
  // Per averaging block (scene.blocks of the planned samples): sums of E_K and Z.
  std::vector<double> block_E_K_, block_Z_;
  std::uint64_t block_first(int b) const;  // the first sample index of block b
};

// What a streamed run did: scene identity, samples, events, stop, audit, steady state.
struct StreamSummary {
  Scene scene;
  std::uint64_t samples = 0;     // produced
  double sample_interval = 0.0;  // [time]
  double sim_time = 0.0;         // the engine's clock at the end [time]
  long long events = 0, collisions = 0;
  double wall_seconds = 0.0;  // the caller's measure of the streaming time [s]
  bool collapsed = false;
  double events_per_free_time = 0.0;  // recent, 2D and 3D
  StopReason stop_reason = StopReason::None;
  double energy_residual = 0.0;
  SteadyState steady;
};
StreamSummary stream_summary(const SampleStream& stream, double wall_seconds);
nlohmann::json to_json(const StreamSummary& s);

// How a stream ended, as its bag and its latched topic carry it to every consumer.
struct StreamEnd {
  std::string stop_reason = "none";  // a StopReason's name, or why the stream was cut off
  bool collapsed = false;            // inelastic collapse: its last samples are a collapsing cluster
  bool complete = false;             // every planned sample was produced
  std::uint64_t samples = 0;         // produced: indices 0 .. samples - 1
  double time = 0.0;                 // simulated time the engine reached [time]
  std::string note;                  // the early-stop note ("" for a complete stream)
  SteadyState steady;
};
// `cut_off`, when not empty, is why the caller ended the stream before the engine did
// ("interrupted", "reset", "new_scene").
StreamEnd stream_end(const SampleStream& stream, const std::string& cut_off = "");
// One line for analyses of a collapsed stream (empty unless end.collapsed): why it is refused,
// and the option that analyses the samples before the collapse.
std::string collapse_refusal(const StreamEnd& end, const std::string& option);

// One line for a run that stopped before the end of its duration (stop_reason collapsed,
// max_events or max_wall_seconds): where it stopped, then `what` it has (its averages or its
// samples); empty when stop_reason is None.
std::string early_stop_note(StopReason stop_reason, double t, const Scene& scene, const std::string& what);
// The stream's: how many of its samples were produced (all of them are in its bag or published).
std::string early_stop_note(const SampleStream& stream);

// A 2D run whose recent events per disk per free-flight time d / c (1-100 in a hard-disk fluid,
// diverging towards close packing) exceed kJammedRate crawls because disks rest on one another
// (seen: cold 2D beds, N = 1000, Lambda = 10, r = 0.9, t = 10-15 of 20 in 60 s): one line saying
// so, and that the TC model lets such contacts go elastic; else (and after a collapse, which has
// its own note) empty.
constexpr double kJammedRate = 1e3;
std::string jammed_note(double recent_events_per_free_time, const Scene& scene, bool collapsed);
std::string jammed_note(const SampleStream& stream);

}  // namespace granular_langevin::core
