// The analyzer node: subscribes to the simulator's scene and telemetry (live, or from
// `rosbag play --clock`), keeps the record, and every so many new samples publishes the
// analysis of the whole record and of a sliding window: spectra (arrays) and fits (scalars).
// With `replicas` K > 1 it keeps one record per replica of the simulator (replica k under
// replica<k>/) and analyses them merged (analysis::analyze_replicas).
// The estimators are the analysis library's: analyze_bag gives the same numbers offline.
#pragma once

#include <diagnostic_updater/diagnostic_updater.h>
#include <dynamic_reconfigure/server.h>
#include <ros/ros.h>

#include <chrono>
#include <deque>
#include <string>

#include "granular_langevin/AnalyzerKnobsConfig.h"
#include "granular_langevin/ComTelemetry.h"
#include "granular_langevin/HorizontalTelemetry.h"
#include "granular_langevin/PlateTelemetry.h"
#include "granular_langevin/SceneInfo.h"
#include "granular_langevin/SimStatus.h"
#include "granular_langevin/StreamEnd.h"
#include "granular_langevin/analysis/record_analysis.hpp"
#include "granular_langevin/core/platform/thread_usage.hpp"
#include "granular_langevin/ros/analysis_messages.hpp"
#include "granular_langevin/ros/spectrogram.hpp"

namespace granular_langevin::ros_wrappers {

// One console line of an analysis: samples, T in c/g, mu-hat and Omega-hat with errors at four
// significant digits, or why there is no fit and how long one takes (the progress's reason).
std::string console_line(const analysis::RecordAnalysis& a, const FitProgress& progress, const std::string& forecast);

class AnalyzerNode {
 public:
  // Reads and validates the parameters; throws core::ConfigError (a bad scene: core::SceneError) naming the bad one.
  AnalyzerNode(ros::NodeHandle nh, ros::NodeHandle private_nh);
  int run();  // until shutdown

 private:
  // One replica's subscriptions and what its scene said (its record is records_[k]).
  struct Source {
    ros::Subscriber scene, com, plate, horizontal, stream_end;
    std::string scene_yaml;  // of the record's scene: another one starts a new record
    bool have_scene = false;
  };
  void subscribe(std::size_t k);
  void on_scene(std::size_t k, const SceneInfo& msg);
  void on_status(const SimStatus& msg);
  bool status_believable(std::uint64_t samples);  // false: counted as rejected
  void on_stream_end(std::size_t k, const StreamEnd& msg);
  template <class Msg>
  void guarded(std::size_t k, const Msg& msg);
  // The records analysed as one (a single record: analysis::analyze_record's result).
  analysis::RecordAnalysis analyze_records(const analysis::AnalysisOptions& options) const;
  bool have_scene() const;          // of every replica
  std::size_t record_size() const;  // samples every record has
  std::uint64_t gaps() const;
  std::uint64_t lost_samples() const;
  void analyze();
  void analyze_guarded();  // analyze(), an exception logged and counted
  void on_knobs(AnalyzerKnobsConfig& config, uint32_t level);
  // "LO:HI,LO:HI" in omega-hat; throws core::ConfigError naming the parameter.
  std::vector<std::pair<double, double>> parse_bands(const std::string& text) const;
  std::string bands_text() const;  // the bands in force, as the parameter reads
  nlohmann::json usage() const;    // the node's CPU so far, split by what it did
  void diagnose(diagnostic_updater::DiagnosticStatusWrapper& status);

  ros::NodeHandle nh_, pnh_;
  diagnostic_updater::Updater updater_;  // rejected messages, gaps, failed analyses
  boost::recursive_mutex knobs_mutex_;
  std::unique_ptr<dynamic_reconfigure::Server<AnalyzerKnobsConfig>> knobs_;
  analysis::AnalysisOptions options_;
  std::size_t update_every_;  // samples between analyses
  double update_seconds_;     // wall time between analyses while samples come [wall s]
  std::chrono::steady_clock::time_point last_analysis_;
  std::string last_line_;      // the console line of the newest analysis
  std::size_t window_;         // sliding-window length [samples]
  double idle_seconds_;        // analyse what is there after this long without data [wall s]
  double max_duty_;            // largest share of wall time spent in rolling analyses
  std::size_t max_ordinates_;  // raw spectrum arrays are block-averaged beyond this
  std::string summary_file_;

  ros::Subscriber status_sub_;
  std::vector<Source> sources_;  // one per replica
  std::uint64_t produced_ = 0;   // samples the simulator says it made (its newest status: all replicas')
  ros::Publisher fit_pub_, window_fit_pub_, plate_fit_pub_, thermal_fit_pub_, progress_pub_;
  std::vector<ros::Publisher> band_fit_pubs_;  // band k >= 2 on ~band<k>_fit, advertised as bands come
  // The record's pace: (wall time, one stream's simulated time) at recent analyses.
  std::deque<std::pair<std::chrono::steady_clock::time_point, double>> pace_points_;
  double pace_time_per_s() const;  // [time per wall s], 0 until two points
  double c_over_g_guess() const;   // c/g from the samples so far [time], 0 without any
  // Record k's options before its samples, and the segment plan of its scene's physics.
  void configure_record(std::size_t k, const core::Scene& scene);
  std::shared_ptr<analysis::SegmentPlan> plan_;
  std::string plan_scene_;               // analysis::replica_identity of the physics plan_ is for
  std::uint64_t samples_behind() const;  // made by the simulator and not yet received
  std::string shared_producers() const;  // "N publishers on TOPIC" for a com topic with several; "" if none
  std::string producers_said_;           // the last analysis's shared_producers()
  std::uint32_t segments_ = 0;           // records started
  bool paused_ = false;                  // the simulator's status says paused
  std::string missing_replicas_;         // scene topics of replicas that never streamed (said once)
  ros::Time last_stamp_;                 // the newest telemetry's stamp: the analyses' stamps
  ros::Publisher spectrum_pub_, window_spectrum_pub_, spectrogram_pub_;
  Spectrogram spectrogram_{kGridLowDecade, kGridBinsPerDecade};

  std::vector<analysis::SampleRecord> records_;  // one per replica
  std::size_t analysed_ = 0;                     // record size at the last analysis
  std::uint64_t analysed_end_ = 0;               // stream index just past the record then
  std::uint64_t record_end() const;              // stream index every record has reached
  std::uint64_t bad_messages_ = 0;               // rejected: logged and skipped
  std::uint64_t failed_analyses_ = 0;
  bool last_refused_ = false;  // the last analysis refused a collapsed stream
  bool end_news_ = false;      // a /stream_end came since the last analysis
  int last_steady_ = -1;       // the last analysis's steady-state verdict (LangevinFit.steady)
  std::chrono::steady_clock::time_point first_data_, last_data_;
  bool have_data_ = false;
  // Where the node's CPU goes (summary file): the main thread's in analyses and
  // in all else (deserialising and storing telemetry), and the whole process's from the start.
  core::ThreadUsage process_start_, main_start_;
  double analysis_cpu_ = 0.0;  // [s]
  std::uint64_t analyses_ = 0;
  std::chrono::steady_clock::time_point next_analysis_;  // the duty budget allows one from here
};

}  // namespace granular_langevin::ros_wrappers
