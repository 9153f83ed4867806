// The analyzer node: glue between ROS and a ROS-free analysis::LiveSession. It subscribes to the
// simulator's scene and telemetry (live, or from `rosbag play --clock`), judges every message
// (a bad one is counted and skipped), feeds the session's records, and when the session says an
// analysis is due publishes the analysis of the whole record and of a sliding window: spectra
// (arrays) and fits (scalars). With `replicas` K > 1 the session keeps one record per replica of
// the simulator (replica k under replica<k>/) and analyses them merged.
// The estimators are the analysis library's: analyze_bag gives the same numbers offline.
#pragma once

#include <diagnostic_updater/diagnostic_updater.h>
#include <dynamic_reconfigure/server.h>
#include <ros/ros.h>

#include <chrono>
#include <deque>
#include <functional>
#include <string>

#include "granular_langevin/AnalyzerKnobsConfig.h"
#include "granular_langevin/ComTelemetry.h"
#include "granular_langevin/HorizontalTelemetry.h"
#include "granular_langevin/PlateTelemetry.h"
#include "granular_langevin/SceneInfo.h"
#include "granular_langevin/SimStatus.h"
#include "granular_langevin/StreamEnd.h"
#include "granular_langevin/analysis/live_session.hpp"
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
  // One replica's subscriptions (its record is the session's record k).
  struct Source {
    ros::Subscriber scene, com, plate, horizontal, stream_end;
    // Telemetry that came before its scene (another connection may overtake the scene's), held
    // (a few) to be judged against the scene when it comes: without it a batch's times cannot be checked.
    std::deque<std::function<void()>> before_scene;
  };
  // What the node publishes: the first band's fit on ~fit, band k's on ~band<k>_fit (advertised
  // as bands come), the scene kind's own fit (plate or thermal wall, advertised with the scene).
  struct Outputs {
    ros::Publisher fit, window_fit, plate_fit, thermal_fit, partial_fit, progress, spectrum, window_spectrum,
        spectrogram;
    std::vector<ros::Publisher> band_fits;
  };
  // What the diagnostics and the summary say of the input and the analyses.
  struct Health {
    std::uint64_t rejected_messages = 0;      // logged and skipped
    std::uint64_t summarised_rejections = 0;  // rejected_messages as the summary file last said
    std::uint64_t failed_analyses = 0;
    bool refused = false;          // the last analysis refused a collapsed stream
    int steady = -1;               // the last analysis's steady-state verdict (LangevinFit.steady)
    std::string mixed_input;       // the last analysis's mixed_input()
    std::string missing_replicas;  // scene topics of replicas that never streamed (said once)
    bool paused = false;           // the simulator's status says paused
    std::uint64_t produced = 0;    // samples the simulator says it made (its newest status: all replicas')
    ros::Time last_stamp;          // the newest telemetry's stamp: the analyses' stamps
  };
  // Where the node's CPU goes (summary file): the main thread's in analyses and in all else
  // (deserialising and storing telemetry), and the whole process's from the start.
  struct Usage {
    core::ThreadUsage process_start, main_start;
    double analysis_cpu = 0.0;  // [s]
    std::uint64_t analyses = 0;
    std::chrono::steady_clock::time_point first_data, last_data;
    std::chrono::steady_clock::time_point last_diagnostics;  // published at least once a wall second
    bool have_data = false;
  };
  void subscribe(std::size_t k);
  void on_scene(std::size_t k, const SceneInfo& msg);
  void on_status(const SimStatus& msg);
  bool status_believable(std::uint64_t samples);  // false: counted as rejected
  void on_stream_end(std::size_t k, const StreamEnd& msg);
  template <class Msg>
  void guarded(std::size_t k, const Msg& msg);
  template <class Msg>
  void on_telemetry(std::size_t k, const boost::shared_ptr<Msg const>& msg);  // held until the scene, then guarded
  void analyze();
  void analyze_guarded();  // analyze(), an exception logged and counted
  void publish(const analysis::RecordAnalysis& whole, const FitProgress& progress, const ros::Time& stamp);
  void write_summary(const analysis::RecordAnalysis& whole, const nlohmann::json& used) const;
  void on_knobs(AnalyzerKnobsConfig& config, uint32_t level);
  // "LO:HI,LO:HI" in omega-hat; throws core::ConfigError naming the parameter.
  std::vector<std::pair<double, double>> parse_bands(const std::string& text) const;
  std::string bands_text() const;  // the bands in force, as the parameter reads
  nlohmann::json usage() const;    // the node's CPU so far, split by what it did
  void diagnose(diagnostic_updater::DiagnosticStatusWrapper& status);
  void say_missing_replicas();           // some replicas' scenes came and others not, said once
  std::uint64_t samples_behind() const;  // made by the simulator and not yet received
  // Input that is not one stream per replica: "N publishers on TOPIC" for a com topic with
  // several, or more replicas streaming than analysed; "" if neither.
  std::string mixed_input() const;

  ros::NodeHandle nh_, pnh_;
  diagnostic_updater::Updater updater_;  // rejected messages, gaps, failed analyses
  boost::recursive_mutex knobs_mutex_;
  std::unique_ptr<dynamic_reconfigure::Server<AnalyzerKnobsConfig>> knobs_;
  analysis::LiveSession session_;
  std::size_t max_ordinates_;  // raw spectrum arrays are block-averaged beyond this
  std::string summary_file_;
  ros::Subscriber status_sub_;
  std::vector<Source> sources_;  // one per replica
  Outputs out_;
  Health health_;
  Usage usage_;
  std::string last_line_;  // the console line of the newest analysis
  Spectrogram spectrogram_{kGridLowDecade, kGridBinsPerDecade};
};

}  // namespace granular_langevin::ros_wrappers
