#include "granular_langevin/nodes/analyzer_node.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>
#include <stdexcept>

#include <ros/callback_queue.h>

#include "granular_langevin/core/platform/stop_signal.hpp"
#include "granular_langevin/nodes/graceful_stop.hpp"
#include "granular_langevin/ros/analysis_messages.hpp"
#include "granular_langevin/ros/scene_params.hpp"
#include "granular_langevin/ros/telemetry.hpp"

namespace granular_langevin::ros_wrappers {

namespace {
// Deep enough for ~1e7 samples in flight while an analysis runs: nothing is dropped.
constexpr double kNoBound = std::numeric_limits<double>::infinity();
// The queue bounds what a node that falls behind holds: past it roscpp drops the oldest batches,
// which the record counts as a gap.
constexpr uint32_t kTelemetryQueue = 20000;
// Longest wait for a message before the loop looks at its clocks (the duty budget's end, the
// idle timeout) [wall s]: bounds how late an analysis that is due without new data runs.
constexpr double kWaitSeconds = 0.02;
// Asked to stop, the node feeds the queued telemetry to the final analysis for at most this
// long, and until nothing came for kWaitSeconds [wall s].
constexpr double kDrainSeconds = 2.0;
// Without every replica's scene this long after the start, some replica never streams [wall s].
constexpr double kMissingReplicaSeconds = 10.0;
// The record's pace is measured over this much wall time [wall s].
constexpr double kPaceSeconds = 20.0;
}  // namespace

std::vector<std::pair<double, double>> AnalyzerNode::parse_bands(const std::string& text) const {
  std::vector<std::pair<double, double>> bands;
  std::stringstream ss(text);
  std::string item;
  while (std::getline(ss, item, ',')) {
    try {
      bands.push_back(analysis::parse_band(item));
    } catch (const std::invalid_argument& e) {
      throw core::ConfigError(pnh_.getNamespace() + "/bands: " + e.what());
    }
  }
  if (bands.empty()) throw core::ConfigError(pnh_.getNamespace() + "/bands: at least one LO:HI");
  return bands;
}

AnalyzerNode::AnalyzerNode(ros::NodeHandle nh, ros::NodeHandle private_nh)
    : nh_(nh), pnh_(private_nh), updater_(nh, private_nh) {
  // A stop request: drain the queue, analyse once more, then shut down (run()). First, before
  // any topic has a connection.
  stop_gracefully();
  std::string bands;
  if (pnh_.getParam("bands", bands)) options_.bands = parse_bands(bands);
  update_every_ = static_cast<std::size_t>(integer_param(pnh_, "update_every", 65536, 64, 1000000000));
  // Also on a wall-clock cadence: at real_time_factor 1 the Fig. 3 scene makes 65536 samples in 14 h.
  update_seconds_ = number_param(pnh_, "update_seconds", 2.0, 0.1, 3600.0);
  window_ = static_cast<std::size_t>(integer_param(pnh_, "window", 262144, 64, 1000000000));
  idle_seconds_ = number_param(pnh_, "idle_seconds", 1.0, 0.01, 3600.0);
  // Unbounded, the rolling analyses took most of a core while a fast scene streamed, and on a
  // two-core machine slowed the simulator on the other (docs/performance.md).
  max_duty_ = number_param(pnh_, "max_duty", 0.25, 0.01, 1.0);
  max_ordinates_ = static_cast<std::size_t>(integer_param(pnh_, "max_ordinates", 65536, 16, 100000000));
  summary_file_ = output_file_param(pnh_, "summary_file");
  options_.hann = bool_param(pnh_, "hann", false);  // Hann taper before the periodogram
  // Samples per periodogram segment (0: from the lowest band edge, once the gas's c/g is known).
  options_.segment_length = static_cast<std::size_t>(integer_param(pnh_, "segment_length", 0, 0, 1 << 24));
  if (options_.segment_length > 0 && options_.segment_length < 64)
    throw core::ConfigError(pnh_.getNamespace() + "/segment_length = " + std::to_string(options_.segment_length) +
                            ": 0 (automatic) or at least 64 samples");
  // A stream that ended in collapse is refused unless asked: then the samples before it.
  options_.before_collapse = bool_param(pnh_, "before_collapse", false);
  const auto replicas = static_cast<std::size_t>(integer_param(pnh_, "replicas", 1, 1, 256));

  records_.resize(replicas);
  sources_.resize(replicas);
  for (std::size_t k = 0; k < replicas; ++k) subscribe(k);
  // The simulator's count of the samples it made: what never arrived at the end is counted too.
  status_sub_ = nh_.subscribe(kStatusTopic, 10, &AnalyzerNode::on_status, this);
  fit_pub_ = pnh_.advertise<LangevinFit>("fit", 10);
  progress_pub_ = pnh_.advertise<FitProgress>("progress", 10);
  window_fit_pub_ = pnh_.advertise<LangevinFit>("window_fit", 10);
  spectrum_pub_ = pnh_.advertise<Spectrum>("spectrum", 2);
  spectrogram_pub_ = pnh_.advertise<sensor_msgs::Image>("spectrogram", 2);
  window_spectrum_pub_ = pnh_.advertise<Spectrum>("window_spectrum", 2);
  // Under ~knobs, as the simulator's: what the server writes is not read back as parameters.
  knobs_ =
      std::make_unique<dynamic_reconfigure::Server<AnalyzerKnobsConfig>>(knobs_mutex_, ros::NodeHandle(pnh_, "knobs"));
  {
    AnalyzerKnobsConfig c = AnalyzerKnobsConfig::__getDefault__();
    c.bands = bands_text();
    c.update_seconds = update_seconds_;
    c.max_duty = max_duty_;
    knobs_->updateConfig(c);  // the parameters in force, not the .cfg defaults
    knobs_->setCallback([this](AnalyzerKnobsConfig& k, uint32_t level) { on_knobs(k, level); });
  }
  updater_.setHardwareID("granular_langevin analyzer");
  updater_.add("analyzer", this, &AnalyzerNode::diagnose);
  last_data_ = std::chrono::steady_clock::now();
  process_start_ = core::process_usage();
  main_start_ = core::this_thread_usage();
}

void AnalyzerNode::subscribe(std::size_t k) {
  ros::NodeHandle nh = k == 0 ? nh_ : ros::NodeHandle(nh_, kReplicaPrefix + std::to_string(k));
  Source& s = sources_[k];
  const auto on = [this, k](auto tag) {
    using Msg = decltype(tag);
    return boost::function<void(const boost::shared_ptr<Msg const>&)>(
        [this, k](const boost::shared_ptr<Msg const>& m) { guarded(k, *m); });
  };
  // Deeper than the one latched message: every scene message that comes is judged and counted.
  s.scene = nh.subscribe<SceneInfo>(kSceneTopic, 16, [this, k](const SceneInfo::ConstPtr& m) { on_scene(k, *m); });
  s.com = nh.subscribe<ComTelemetry>(kComTopic, kTelemetryQueue, on(ComTelemetry()));
  // Both side channels until the scene says which it has (a replay sends its first batches
  // right after the scene); on_scene lets go of the other.
  s.plate = nh.subscribe<PlateTelemetry>(kPlateTopic, kTelemetryQueue, on(PlateTelemetry()));
  s.horizontal = nh.subscribe<HorizontalTelemetry>(kHorizontalTopic, kTelemetryQueue, on(HorizontalTelemetry()));
  s.stream_end =
      nh.subscribe<StreamEnd>(kStreamEndTopic, 4, [this, k](const StreamEnd::ConstPtr& m) { on_stream_end(k, *m); });
}

bool AnalyzerNode::have_scene() const {
  for (const Source& s : sources_)
    if (!s.have_scene) return false;
  return true;
}

std::size_t AnalyzerNode::record_size() const {
  std::size_t n = records_.front().size();
  for (const auto& r : records_) n = std::min(n, r.size());
  return n;
}

std::uint64_t AnalyzerNode::record_end() const {
  std::uint64_t end = records_.front().first_index() + records_.front().size();
  for (const auto& r : records_) end = std::min<std::uint64_t>(end, r.first_index() + r.size());
  return end;
}

std::uint64_t AnalyzerNode::gaps() const {
  std::uint64_t n = 0;
  for (const auto& r : records_) n += r.gaps();
  return n;
}

std::uint64_t AnalyzerNode::lost_samples() const {
  std::uint64_t n = 0;
  for (const auto& r : records_) n += r.lost_samples();
  return n;
}

analysis::RecordAnalysis AnalyzerNode::analyze_records(const analysis::AnalysisOptions& options) const {
  return records_.size() == 1 ? analysis::analyze_record(records_.front(), options)
                              : analysis::analyze_replicas(records_, options);
}

// A bad message (NaN, wrong lengths, a scene that does not validate) is reported and
// skipped: the node never crashes on its input.
template <class Msg>
void AnalyzerNode::guarded(std::size_t k, const Msg& msg) {
  analysis::SampleRecord& record = records_[k];
  try {
    feed(record, msg);
    if (record.end && record.com_end() > record.end->samples) {
      // The end came first and counted fewer samples than the stream has since given: not this stream's.
      ++bad_messages_;
      ROS_ERROR("analyzer: rejected a /stream_end of %llu samples: the stream has given %llu",
                static_cast<unsigned long long>(record.end->samples),
                static_cast<unsigned long long>(record.com_end()));
      record.end.reset();
    }
    last_stamp_ = std::max(last_stamp_, msg.header.stamp);
    last_data_ = std::chrono::steady_clock::now();
    if (!have_data_) first_data_ = last_data_, have_data_ = true;
  } catch (const std::exception& e) {  // any of them: a node never dies of its input
    ++bad_messages_;
    ROS_ERROR_THROTTLE(5.0, "analyzer: skipped a bad telemetry message: %s", e.what());
  }
}

// A count no stream of this scene can reach (its replicas' whole streams) is no count: a
// damaged or forged status would make every unreceived sample a number from nowhere. A status
// that comes before the scene is held and judged when the scene comes.
bool AnalyzerNode::status_believable(std::uint64_t samples) {
  if (!have_scene()) return true;
  const double most = double(records_.size()) * double(core::SampleStream::samples_of(records_.front().scene()));
  if (double(samples) <= most) return true;
  ++bad_messages_;
  ROS_ERROR_THROTTLE(5.0,
                     "analyzer: rejected a /status: samples = %llu, more than %zu replicas of this scene make (%.0f)",
                     static_cast<unsigned long long>(samples), records_.size(), most);
  return false;
}

void AnalyzerNode::on_status(const SimStatus& msg) {
  if (!status_believable(msg.samples)) return;
  produced_ = msg.samples;
  if (msg.paused != paused_)
    ROS_INFO("analyzer: the stream %s", msg.paused ? "is paused: the record waits" : "goes on");
  paused_ = msg.paused;
}

void AnalyzerNode::on_stream_end(std::size_t k, const StreamEnd& msg) {
  // A reset or a new scene ends the old stream while the next one starts: its end says nothing
  // of the record, which restarts with the new stream.
  if (msg.stop_reason == "reset" || msg.stop_reason == "new_scene") return;
  analysis::SampleRecord& record = records_[k];
  // An end that claims fewer samples than have come, or more than the scene's whole stream,
  // is not this stream's: it would refuse or cut a good record. (It may come before the last
  // batches, which travel on other connections, so more than have come is fine.)
  const double most = sources_[k].have_scene ? double(core::SampleStream::samples_of(record.scene())) : kNoBound;
  if (msg.samples < record.com_end() || double(msg.samples) > most) {
    ++bad_messages_;
    ROS_ERROR_THROTTLE(5.0,
                       "analyzer: rejected a /stream_end: samples = %llu, where %llu have come and the scene "
                       "makes at most %.0f",
                       static_cast<unsigned long long>(msg.samples), static_cast<unsigned long long>(record.com_end()),
                       most);
    return;
  }
  record.end = stream_end_from_message(msg);
  end_news_ = true;  // analysed again, with what the end says, even if no sample follows
  if (record.end->collapsed && !options_.before_collapse)
    ROS_ERROR("analyzer: %s%s", records_.size() > 1 ? ("replica " + std::to_string(k) + ": ").c_str() : "",
              core::collapse_refusal(*record.end, "before_collapse:=true").c_str());
}

void AnalyzerNode::on_knobs(AnalyzerKnobsConfig& c, uint32_t /*level*/) {
  // All or nothing: a refused value leaves every knob as it was, and the server reports those.
  try {
    if (!(c.update_seconds >= 0.1 && c.update_seconds <= 3600.0))
      throw core::ConfigError("update_seconds = " + std::to_string(c.update_seconds) + ": allowed [0.1, 3600] wall s");
    if (!(c.max_duty >= 0.01 && c.max_duty <= 1.0))
      throw core::ConfigError("max_duty = " + std::to_string(c.max_duty) + ": allowed [0.01, 1]");
    options_.bands = parse_bands(c.bands);
    update_seconds_ = c.update_seconds;
    max_duty_ = c.max_duty;
  } catch (const core::ConfigError& e) {
    ROS_ERROR("analyzer: knobs refused, the analysis goes on unchanged: %s", e.what());
  }
  c.bands = bands_text();
  c.update_seconds = update_seconds_;
  c.max_duty = max_duty_;
}

std::string AnalyzerNode::bands_text() const {
  std::ostringstream text;
  for (const auto& [lo, hi] : options_.bands) text << (text.tellp() > 0 ? "," : "") << lo << ":" << hi;
  return text.str();
}

void AnalyzerNode::on_scene(std::size_t k, const SceneInfo& msg) {
  Source& source = sources_[k];
  analysis::SampleRecord& record = records_[k];
  const bool first_scene = !have_scene();  // a status held till now is judged after it
  try {
    const core::Scene scene = scene_from_message(msg);
    const double dt = core::SampleStream::interval_of(scene);
    if (!(std::abs(msg.sample_interval - dt) <= 1e-12 * dt))
      throw core::ConfigError("sample_interval = " + std::to_string(msg.sample_interval) +
                              " is not the interval its scene streams at (" + std::to_string(dt) + ")");
    require_ros_time(scene);
    if (source.have_scene && msg.yaml != source.scene_yaml) {
      // New physics (the simulator's knobs): its samples are another stream, fitted apart.
      if (k == 0) {
        ++segments_;
        ROS_INFO("analyzer: a new segment (new physics): the record starts again");
      }
      record = analysis::SampleRecord();
      pace_points_.clear();
      analysed_ = analysed_end_ = 0;
      spectrogram_ = Spectrogram(kGridLowDecade, kGridBinsPerDecade);
    }
    if (!source.have_scene || msg.yaml != source.scene_yaml) configure_record(k, scene);
    source.scene_yaml = msg.yaml;
    record.set_scene(scene);
    if (!source.have_scene) {
      // Only the channels the scene has: no plate fit in a thermal-wall scene, no x in 1D.
      if (scene.boundary.type == core::BoundaryType::VibratingPlate) {
        if (!plate_fit_pub_) plate_fit_pub_ = pnh_.advertise<PlateFit>("plate_fit", 10);
      } else {
        source.plate.shutdown();
        if (scene.boundary.type == core::BoundaryType::ThermalWall && !thermal_fit_pub_)
          thermal_fit_pub_ = pnh_.advertise<ThermalFit>("thermal_fit", 10);
      }
      if (scene.dimension != 2) source.horizontal.shutdown();
    }
    if (!source.have_scene && k == 0) segments_ = std::max<std::uint32_t>(segments_, 1);
    source.have_scene = true;
    if (first_scene && !status_believable(produced_)) produced_ = 0;
  } catch (const std::exception& e) {  // SceneError, or whatever a malformed message raises
    ++bad_messages_;
    ROS_ERROR("analyzer: the scene message does not validate: %s", e.what());
  }
}

std::string console_line(const analysis::RecordAnalysis& a, const FitProgress& progress, const std::string& forecast) {
  char line[1024];
  const int n = std::snprintf(line, sizeof line, "%llu samples%s%s", static_cast<unsigned long long>(progress.samples),
                              a.replicas > 1 ? (" of " + std::to_string(a.replicas) + " replicas each").c_str() : "",
                              a.samples > 0 ? ", " : ": ");
  if (a.samples == 0 || a.fits.empty() || !a.fits[0].free.ok) {
    // The forecast and the failure's name; the whole reason is on ~progress.
    const std::string why = a.refused ? a.message : a.message.substr(0, a.message.find(':'));
    std::snprintf(line + n, sizeof line - std::size_t(n), "no fit yet: %s(%s)", forecast.c_str(), why.c_str());
  } else {
    const analysis::BandFit& b = a.fits[0];
    std::snprintf(line + n, sizeof line - std::size_t(n),
                  "T = %.4g c/g: mu_hat %.4g +- %.2g, Omega_hat %.4g +- %.2g (band %g:%g)", a.sim_time_c_over_g,
                  b.mu_hat.value, b.mu_hat.error, b.omega_hat.value, b.omega_hat.error, b.lo, b.hi);
  }
  return line;
}

double AnalyzerNode::pace_time_per_s() const {
  if (pace_points_.size() < 2) return 0.0;
  const double wall = std::chrono::duration<double>(pace_points_.back().first - pace_points_.front().first).count();
  return wall > 0.0 ? (pace_points_.back().second - pace_points_.front().second) / wall : 0.0;
}

double AnalyzerNode::c_over_g_guess() const {
  const analysis::SampleRecord& r = records_.front();
  if (!r.accumulator() || !have_scene()) return 0.0;
  return std::sqrt(2.0 * r.accumulator()->mean_E_K() / r.scene().mass) / r.scene().gravity;
}

void AnalyzerNode::configure_record(std::size_t k, const core::Scene& scene) {
  // One plan for the replicas of one physics, decided by replica 0: their segments share one
  // grid. New physics (whichever replica hears of it first) has its own c/g, so a new plan.
  const std::string identity = analysis::replica_identity(scene);
  if (!plan_ || identity != plan_scene_) plan_ = std::make_shared<analysis::SegmentPlan>(), plan_scene_ = identity;
  analysis::AnalysisOptions o = options_;
  o.last = window_;  // the records keep that many samples for the window's fit
  records_[k].configure(o, plan_, k == 0);
}

std::string AnalyzerNode::shared_producers() const {
  std::string said;
  for (const Source& s : sources_)
    if (s.com && s.com.getNumPublishers() > 1)
      said +=
          (said.empty() ? "" : "; ") + std::to_string(s.com.getNumPublishers()) + " publishers on " + s.com.getTopic();
  return said;
}

std::uint64_t AnalyzerNode::samples_behind() const {
  std::uint64_t end = 0;
  for (const auto& r : records_) end += r.com_end();
  return produced_ > end ? produced_ - end : 0;
}

void AnalyzerNode::diagnose(diagnostic_updater::DiagnosticStatusWrapper& status) {
  if (!missing_replicas_.empty())
    status.summary(diagnostic_msgs::DiagnosticStatus::ERROR, "replicas missing:" + missing_replicas_);
  else if (!producers_said_.empty())
    status.summary(diagnostic_msgs::DiagnosticStatus::ERROR, producers_said_);
  else if (last_refused_)
    status.summary(diagnostic_msgs::DiagnosticStatus::ERROR, "the stream collapsed: not analysed");
  else if (failed_analyses_ > 0)
    status.summary(diagnostic_msgs::DiagnosticStatus::WARN, "analyses failed (see the log)");
  else if (last_steady_ == 0)
    status.summary(diagnostic_msgs::DiagnosticStatus::WARN, "not a steady state (see steady_note)");
  else if (bad_messages_ > 0)
    status.summary(diagnostic_msgs::DiagnosticStatus::WARN, "bad messages rejected");
  else if (gaps() > 0)
    status.summary(diagnostic_msgs::DiagnosticStatus::WARN, "samples lost in gaps");
  else
    status.summary(diagnostic_msgs::DiagnosticStatus::OK, have_scene() ? "analysing" : "waiting for /scene");
  status.add("steady", last_steady_ == 1 ? "true" : last_steady_ == 0 ? "false" : "unknown");
  status.add("rejected_messages", bad_messages_);
  status.add("failed_analyses", failed_analyses_);
  status.add("replicas", records_.size());
  status.add("gaps", gaps());
  status.add("lost_samples", lost_samples());
  status.add("record_samples", record_size());
  status.add("samples_behind", samples_behind());  // made by the simulator, not yet received
  status.add("analyses", analyses_);
}

nlohmann::json AnalyzerNode::usage() const {
  const double process = (core::process_usage() - process_start_).cpu_seconds;
  const double main = (core::this_thread_usage() - main_start_).cpu_seconds;
  nlohmann::json j;
  j["data_wall_seconds"] = have_data_ ? std::chrono::duration<double>(last_data_ - first_data_).count() : 0.0;
  j["process_cpu_seconds"] = process;
  j["analysis_cpu_seconds"] = analysis_cpu_;
  j["ingest_cpu_seconds"] = main - analysis_cpu_;  // callbacks: deserialise, check, store
  j["receive_cpu_seconds"] = process - main;       // roscpp's threads: the socket reads
  j["analyses"] = analyses_;
  return j;
}

void AnalyzerNode::analyze() {
  const nlohmann::json used = usage();  // before this analysis: the last one's is the stream's
  const double cpu0 = core::this_thread_usage().cpu_seconds;
  analysed_ = record_size();
  analysed_end_ = record_end();
  const ros::Time stamp = last_stamp_;  // the clock's, which goes forward across segments
  // Two producers on one topic set interleave two streams' indices: no analysis of that mix.
  const std::string producers = shared_producers();
  if (!producers.empty() && producers != producers_said_)
    ROS_ERROR("analyzer: %s: their samples would mix, so nothing is analysed until one remains", producers.c_str());
  producers_said_ = producers;
  analysis::RecordAnalysis whole;
  if (producers.empty()) {
    whole = analyze_records(options_);
  } else {
    whole.refused = true;
    whole.message = producers + ": two streams would mix; not analysed";
  }
  // The pace over the last kPaceSeconds of wall time: a knob or a pause changes it.
  const analysis::SampleRecord& lead = records_.front();
  const auto now = std::chrono::steady_clock::now();
  pace_points_.emplace_back(now, lead.t_first() + double(record_size()) * lead.dt());
  while (pace_points_.size() > 2 && std::chrono::duration<double>(now - pace_points_[1].first).count() > kPaceSeconds)
    pace_points_.pop_front();
  ProgressContext context;
  context.record_samples = record_size();
  context.record_time = double(record_size()) * lead.dt();
  context.segments = segments_;
  context.pace_time_per_s = pace_time_per_s();
  context.c_over_g_guess = c_over_g_guess();
  const double cg = whole.sim_time_c_over_g > 0.0 ? whole.sim_time / whole.sim_time_c_over_g : context.c_over_g_guess;
  context.pace_c_over_g_per_s = cg > 0.0 ? context.pace_time_per_s / cg : 0.0;
  FitProgress progress = progress_message(whole, context);
  progress.header.stamp = stamp;
  progress_pub_.publish(progress);
  last_line_ = console_line(whole, progress, forecast_text(progress, context));
  ROS_INFO("analyzer: %s", last_line_.c_str());
  // Each band's fit, only where it has one: no NaN for rqt_plot's autoscale to meet.
  for (std::size_t k = 0; k < whole.fits.size(); ++k) {
    std::optional<LangevinFit> fit = fit_message(whole, k);
    if (!fit) continue;
    fit->header.stamp = stamp;
    if (k == 0) {
      fit_pub_.publish(*fit);
      continue;
    }
    while (band_fit_pubs_.size() < k)
      band_fit_pubs_.push_back(
          pnh_.advertise<LangevinFit>("band" + std::to_string(band_fit_pubs_.size() + 2) + "_fit", 10));
    band_fit_pubs_[k - 1].publish(*fit);
  }
  const int steady = progress.steady;
  last_refused_ = whole.refused;
  if (steady == 0 && last_steady_ != 0) ROS_WARN("analyzer: %s", progress.steady_note.c_str());
  last_steady_ = steady;
  // The spectrogram's column is kept whoever listens (one per analysis, cheap); the arrays and
  // the image are built only for a subscriber.
  spectrogram_.add(display_grid(whole).P, progress.fitted ? whole.fits.front().omega_hat.value : std::nan(""));
  if (spectrum_pub_.getNumSubscribers() > 0) {  // no work for topics nobody subscribes to
    Spectrum s = spectrum_message(whole, max_ordinates_);
    s.header.stamp = stamp;
    spectrum_pub_.publish(s);
  }
  if (spectrogram_pub_.getNumSubscribers() > 0) {
    sensor_msgs::Image img = spectrogram_.image();
    img.header.stamp = stamp;
    spectrogram_pub_.publish(img);
  }
  if (whole.plate && plate_fit_pub_) {
    PlateFit p = plate_fit_message(*whole.plate);
    p.replicas = static_cast<uint32_t>(whole.replicas);
    p.header.stamp = stamp;
    plate_fit_pub_.publish(p);
  }
  if (whole.thermal && thermal_fit_pub_) {
    ThermalFit t = thermal_fit_message(*whole.thermal);
    t.replicas = static_cast<uint32_t>(whole.replicas);
    t.header.stamp = stamp;
    thermal_fit_pub_.publish(t);
  }
  if (record_size() > window_ &&
      (window_fit_pub_.getNumSubscribers() > 0 || window_spectrum_pub_.getNumSubscribers() > 0)) {
    analysis::AnalysisOptions w = options_;
    w.last = window_;
    const analysis::RecordAnalysis win = analyze_records(w);
    if (std::optional<LangevinFit> wf = fit_message(win)) {
      wf->header.stamp = stamp;
      window_fit_pub_.publish(*wf);
    }
    if (window_spectrum_pub_.getNumSubscribers() > 0) {
      Spectrum s = spectrum_message(win, max_ordinates_);
      s.header.stamp = stamp;
      window_spectrum_pub_.publish(s);
    }
  }
  if (!summary_file_.empty()) {
    nlohmann::json j = analysis::to_json(whole);
    j["bad_messages"] = bad_messages_;
    j["rejected_messages"] = bad_messages_;  // the same count, under the name diagnostics use
    j["failed_analyses"] = failed_analyses_;
    // Every sample the simulator made, counted once: received, lost in a gap, or not (yet)
    // arrived after the newest one received (the stream's end, cut off by a stall).
    // Replicas: summed over them (the simulator's status counts all replicas' samples).
    std::uint64_t received = 0, lost = 0, com_end = 0;
    for (const analysis::SampleRecord& r : records_)
      received += r.com_received(), lost += r.com_lost(), com_end += r.com_end();
    j["produced_samples"] = std::max(produced_, com_end);
    j["com_received_samples"] = received;
    j["com_lost_samples"] = lost;
    j["unreceived_samples"] = produced_ > com_end ? produced_ - com_end : 0;
    j["segment_length"] = whole.segment_length;
    j["record_samples"] = record_size();  // analyze_bag --window this many: the same fit
    j["analyzer_usage"] = used;
    write_output_file(summary_file_, j.dump() + "\n");  // replaced whole: never read half-written
  }
  analysis_cpu_ += core::this_thread_usage().cpu_seconds - cpu0;
  ++analyses_;
}

void AnalyzerNode::analyze_guarded() {
  try {
    analyze();
    updater_.force_update();
  } catch (const std::exception& e) {
    // The record is the data, not this analysis: the node goes on and analyses again later.
    analysed_ = record_size();
    analysed_end_ = record_end();
    ++failed_analyses_;
    ROS_ERROR_THROTTLE(10.0, "analyzer: an analysis failed and was skipped: %s", e.what());
    updater_.force_update();
  }
}

int AnalyzerNode::run() {
  ros::CallbackQueue& queue = *ros::getGlobalCallbackQueue();
  const auto started = std::chrono::steady_clock::now();
  bool missing_said = false;
  while (ros::ok() && !core::stop_requested()) {
    // Wait for telemetry rather than poll every 2 ms: a third fewer context switches over a
    // streamed run (docs/performance.md), and no wake-ups at all while nothing arrives.
    queue.callAvailable(ros::WallDuration(kWaitSeconds));
    // Some replicas' scenes came and others not: the simulator runs fewer replicas than this
    // analyzer waits for, and nothing would ever be analysed. Said once, loudly.
    if (!missing_said && !have_scene() &&
        std::chrono::duration<double>(std::chrono::steady_clock::now() - started).count() > kMissingReplicaSeconds) {
      std::string missing;
      bool any = false;
      for (std::size_t k = 0; k < sources_.size(); ++k) {
        any = any || sources_[k].have_scene;
        if (!sources_[k].have_scene) missing += " " + sources_[k].scene.getTopic();
      }
      if (any) {
        missing_said = true;
        missing_replicas_ = missing;
        ROS_ERROR(
            "analyzer: replicas = %zu, but no scene on%s after %.0f s: does the simulator run %zu replicas? "
            "Nothing is analysed until every replica streams",
            sources_.size(), missing.c_str(), kMissingReplicaSeconds, sources_.size());
        updater_.force_update();
      }
    }
    // Stream indices, not sizes: a record that restarted can be as long as at the last analysis.
    const std::size_t n = record_size();
    const std::uint64_t end = record_end();
    const bool fresh = end != analysed_end_ || end_news_;  // new data or news of the end, or a restart
    const bool restarted = end < analysed_end_;            // a reset stream starts over at index 0
    if (restarted) {                                       // said once: the record's end is where the new stream is now
      ++segments_;
      pace_points_.clear();
      analysed_end_ = end, analysed_ = n;
      ROS_INFO("analyzer: a new segment (reset): the record starts again");
    }
    const double idle = std::chrono::duration<double>(std::chrono::steady_clock::now() - last_data_).count();
    // Re-analyse every update_every samples (an analysis costs the same however long the
    // record) within the duty budget, and whatever is there once the data stop.
    const std::size_t step = update_every_;
    const auto now = std::chrono::steady_clock::now();
    const bool cadence = std::chrono::duration<double>(now - last_analysis_).count() >= update_seconds_;
    const bool due =
        ((end >= analysed_end_ + step || cadence) && now >= next_analysis_) || restarted || idle > idle_seconds_;
    if (have_scene() && fresh && due && (n >= 64 || cadence)) {
      last_analysis_ = now;
      end_news_ = false;
      analyze_guarded();
      // An analysis that took D wall seconds is followed by D (1 / max_duty - 1) without one.
      const auto took = std::chrono::steady_clock::now() - now;
      next_analysis_ = now + std::chrono::duration_cast<std::chrono::steady_clock::duration>(took / max_duty_);
    }
  }
  // Asked to stop: feed what is queued or still in the sockets, then analyse it all once
  // more (published and in the summary file) before roscpp shuts down.
  const auto drain_end = std::chrono::steady_clock::now() + std::chrono::duration<double>(kDrainSeconds);
  while (ros::ok() && std::chrono::steady_clock::now() < drain_end) {
    const std::uint64_t before = record_end();
    queue.callAvailable(ros::WallDuration(kWaitSeconds));
    if (queue.isEmpty() && record_end() == before) break;
  }
  // Also when a stream ended too short to analyse (a run stopped before its first samples):
  // the summary file then says why ("fewer than 64 samples") instead of not being there.
  if (have_scene() && (record_end() != analysed_end_ || analyses_ == 0)) analyze_guarded();
  if (have_scene()) ROS_INFO("analyzer: final: %s", last_line_.c_str());
  ros::shutdown();
  return 0;
}

}  // namespace granular_langevin::ros_wrappers
