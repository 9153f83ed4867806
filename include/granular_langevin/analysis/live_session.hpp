// A live analysis of K replicas' streams as their batches come: their records (one segment plan
// for the replicas of one physics), when to analyse (every so many samples or wall seconds,
// within a duty budget, and once the data stop), the record's pace, and restarts (a reset stream
// back at index 0, new physics). ROS-free: the analyzer node feeds it messages and publishes
// what it analyses; its gtests feed it samples.
#pragma once

#include <chrono>
#include <cstdint>
#include <deque>
#include <memory>
#include <string>
#include <vector>

#include "granular_langevin/analysis/record_analysis.hpp"

namespace granular_langevin::analysis {

class LiveSession {
 public:
  using Clock = std::chrono::steady_clock;
  struct Schedule {
    std::size_t update_every = 65536;  // analyse every this many new samples ...
    double update_seconds = 2.0;       // ... or this much wall time while samples come [wall s]
    double idle_seconds = 1.0;         // and whatever is there once nothing came this long [wall s]
    double max_duty = 0.25;            // largest share of wall time spent analysing
  };
  // `options.last`: the window the records keep for the sliding fit [samples].
  LiveSession(std::size_t replicas, AnalysisOptions options, Schedule schedule);

  std::size_t replicas() const { return records_.size(); }
  SampleRecord& record(std::size_t k) { return records_.at(k); }
  const SampleRecord& record(std::size_t k) const { return records_.at(k); }
  const std::vector<SampleRecord>& records() const { return records_; }
  AnalysisOptions& options() { return options_; }  // bands and the like, for the next analysis
  const AnalysisOptions& options() const { return options_; }
  Schedule& schedule() { return schedule_; }

  // Replica k's stream is of `scene`. A scene other than its record's (new physics) starts the
  // record again (replica 0's: a new segment); true then.
  bool take_scene(std::size_t k, const core::Scene& scene);
  bool has_scene(std::size_t k) const { return has_scene_.at(k); }
  bool have_scenes() const;  // of every replica

  std::size_t size() const;   // samples every record has
  std::uint64_t end() const;  // stream index every record has reached
  std::uint64_t gaps() const;
  std::uint64_t lost_samples() const;
  std::uint32_t segments() const { return segments_; }  // records started
  // The records analysed as one (a single record: analyze_record's); `window`: the last
  // options().last samples only.
  RecordAnalysis analyze(bool window = false) const;
  double c_over_g_guess() const;  // from the lead's samples so far [time], 0 without any

  void end_news() { end_news_ = true; }  // a stream's end came: analysed again, even with no new sample
  // A record that went back (a reset stream at index 0): true once, and the schedule and pace
  // count from there.
  bool restarted();
  // Whether an analysis is due at `now`, `idle` wall seconds after the last data.
  bool due(Clock::time_point now, double idle) const;
  // An analysis started at `started` (the record as it is now) and ended at `finished`; a failed
  // one too, so that it is not retried at once.
  void analysed(Clock::time_point started, Clock::time_point finished);
  bool analysed_all() const { return end() == analysed_end_; }  // nothing new since the last analysis
  // The record's pace over the last wall seconds: a point at each analysis, and the simulated time
  // of the record per wall second between them (0 until two points).
  void mark_pace(Clock::time_point now);
  double pace_time_per_s() const;

 private:
  AnalysisOptions options_;
  Schedule schedule_;
  std::vector<SampleRecord> records_;
  std::vector<bool> has_scene_;
  std::shared_ptr<SegmentPlan> plan_;
  std::string plan_scene_;  // replica_identity of the physics plan_ is for
  std::uint32_t segments_ = 0;
  std::uint64_t analysed_end_ = 0;  // stream index just past the record at the last analysis
  bool end_news_ = false;
  bool any_analysis_ = false;
  Clock::time_point last_analysis_, next_analysis_;  // the duty budget allows one from next_analysis_
  // The record's pace: (wall time, one stream's simulated time) at recent analyses.
  std::deque<std::pair<Clock::time_point, double>> pace_points_;
};

}  // namespace granular_langevin::analysis
