#include "granular_langevin/nodes/analyzer_node.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>
#include <stdexcept>

#include <ros/callback_queue.h>
#include <ros/master.h>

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
// Telemetry held for a scene not yet come [messages]: only what overtook the scene's own message,
// so a few; a stream whose scenes never validate must not pile its batches up in memory.
constexpr std::size_t kHeldBeforeScene = 64;
// Longest wait for a message before the loop looks at its clocks (the duty budget's end, the
// idle timeout) [wall s]: bounds how late an analysis that is due without new data runs.
constexpr double kWaitSeconds = 0.02;
// Asked to stop, the node feeds the queued telemetry to the final analysis for at most this
// long, and until nothing came for kWaitSeconds [wall s].
constexpr double kDrainSeconds = 2.0;
// Without every replica's scene this long after the start, some replica never streams [wall s].
constexpr double kMissingReplicaSeconds = 10.0;

// "LO:HI,LO:HI" in omega-hat; throws core::ConfigError naming the parameter (`ns`/bands).
std::vector<std::pair<double, double>> bands_from(const std::string& text, const std::string& ns) {
  std::vector<std::pair<double, double>> bands;
  std::stringstream ss(text);
  std::string item;
  while (std::getline(ss, item, ',')) {
    try {
      bands.push_back(analysis::parse_band(item));
    } catch (const std::invalid_argument& e) {
      throw core::ConfigError(ns + "/bands: " + e.what());
    }
  }
  if (bands.empty()) throw core::ConfigError(ns + "/bands: at least one LO:HI");
  return bands;
}

// The session the parameters ask for: replicas, bands, schedule, window, segment length.
analysis::LiveSession session_from(ros::NodeHandle& pnh) {
  analysis::AnalysisOptions options;
  std::string bands;
  if (pnh.getParam("bands", bands)) options.bands = bands_from(bands, pnh.getNamespace());
  analysis::LiveSession::Schedule schedule;
  schedule.update_every = static_cast<std::size_t>(integer_param(pnh, "update_every", 65536, 64, 1000000000));
  // Also on a wall-clock cadence: at real_time_factor 1 the Fig. 3 scene makes 65536 samples in 14 h.
  schedule.update_seconds = number_param(pnh, "update_seconds", 2.0, 0.1, 3600.0);
  // The records keep that many samples for the sliding window's fit.
  options.last = static_cast<std::size_t>(integer_param(pnh, "window", 262144, 64, 1000000000));
  schedule.idle_seconds = number_param(pnh, "idle_seconds", 1.0, 0.01, 3600.0);
  // Unbounded, the rolling analyses took most of a core while a fast scene streamed, and on a
  // two-core machine slowed the simulator on the other (docs/performance.md).
  schedule.max_duty = number_param(pnh, "max_duty", 0.25, 0.01, 1.0);
  options.hann = bool_param(pnh, "hann", false);  // Hann taper before the periodogram
  // Also the Langevin fit of the part of Z that E_K does not explain (~partial_fit).
  options.partial = bool_param(pnh, "partial", false);
  // Samples per periodogram segment (0: from the lowest band edge, once the gas's c/g is known).
  options.segment_length = static_cast<std::size_t>(integer_param(pnh, "segment_length", 0, 0, 1 << 24));
  if (options.segment_length > 0 && options.segment_length < 64)
    throw core::ConfigError(pnh.getNamespace() + "/segment_length = " + std::to_string(options.segment_length) +
                            ": 0 (automatic) or at least 64 samples");
  // A stream that ended in collapse is refused unless asked: then the samples before it.
  options.before_collapse = bool_param(pnh, "before_collapse", false);
  const auto replicas = static_cast<std::size_t>(integer_param(pnh, "replicas", 1, 1, kMaxReplicas));
  return analysis::LiveSession(replicas, options, schedule);
}
}  // namespace

std::vector<std::pair<double, double>> AnalyzerNode::parse_bands(const std::string& text) const {
  return bands_from(text, pnh_.getNamespace());
}

AnalyzerNode::AnalyzerNode(ros::NodeHandle nh, ros::NodeHandle private_nh)
    : nh_(nh), pnh_(private_nh), updater_(nh, private_nh), session_(session_from(pnh_)) {
  // A stop request: drain the queue, analyse once more, then shut down (run()). First, before
  // any topic has a connection.
  stop_gracefully();
  max_ordinates_ = static_cast<std::size_t>(integer_param(pnh_, "max_ordinates", 65536, 16, 100000000));
  summary_file_ = output_file_param(pnh_, "summary_file");
  sources_.resize(session_.replicas());
  for (std::size_t k = 0; k < sources_.size(); ++k) subscribe(k);
  // The simulator's count of the samples it made: what never arrived at the end is counted too.
  status_sub_ = nh_.subscribe(kStatusTopic, 10, &AnalyzerNode::on_status, this);
  out_.fit = pnh_.advertise<LangevinFit>("fit", 10);
  out_.progress = pnh_.advertise<FitProgress>("progress", 10);
  out_.window_fit = pnh_.advertise<LangevinFit>("window_fit", 10);
  out_.spectrum = pnh_.advertise<Spectrum>("spectrum", 2);
  out_.spectrogram = pnh_.advertise<sensor_msgs::Image>("spectrogram", 2);
  out_.window_spectrum = pnh_.advertise<Spectrum>("window_spectrum", 2);
  // Every fit a user may plot is advertised from the start, since rqt_plot drops a field whose
  // topic is not yet advertised; the later bands' and the partial fit are latched, each message
  // going out with its fit.
  for (std::size_t k = 1; k < session_.options().bands.size(); ++k)
    out_.band_fits.push_back(pnh_.advertise<LangevinFit>("band" + std::to_string(k + 1) + "_fit", 10, /*latch=*/true));
  if (session_.options().partial) out_.partial_fit = pnh_.advertise<PartialFit>("partial_fit", 10, /*latch=*/true);
  // Under ~knobs, as the simulator's: what the server writes is not read back as parameters.
  knobs_ =
      std::make_unique<dynamic_reconfigure::Server<AnalyzerKnobsConfig>>(knobs_mutex_, ros::NodeHandle(pnh_, "knobs"));
  {
    AnalyzerKnobsConfig c = AnalyzerKnobsConfig::__getDefault__();
    c.bands = bands_text();
    c.update_seconds = session_.schedule().update_seconds;
    c.max_duty = session_.schedule().max_duty;
    knobs_->updateConfig(c);  // the parameters in force, not the .cfg defaults
    knobs_->setCallback([this](AnalyzerKnobsConfig& k, uint32_t level) { on_knobs(k, level); });
  }
  updater_.setHardwareID("granular_langevin analyzer");
  updater_.add("analyzer", this, &AnalyzerNode::diagnose);
  usage_.last_data = std::chrono::steady_clock::now();
  usage_.process_start = core::process_usage();
  usage_.main_start = core::this_thread_usage();
}

void AnalyzerNode::subscribe(std::size_t k) {
  ros::NodeHandle nh = k == 0 ? nh_ : ros::NodeHandle(nh_, kReplicaPrefix + std::to_string(k));
  Source& s = sources_[k];
  const auto on = [this, k](auto tag) {
    using Msg = decltype(tag);
    return boost::function<void(const boost::shared_ptr<Msg const>&)>(
        [this, k](const boost::shared_ptr<Msg const>& m) { on_telemetry(k, m); });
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

template <class Msg>
void AnalyzerNode::on_telemetry(std::size_t k, const boost::shared_ptr<Msg const>& msg) {
  std::deque<std::function<void()>>& held = sources_[k].before_scene;
  // Bounded: beyond it, the oldest is judged without the scene.
  if (!session_.has_scene(k)) {
    held.push_back([this, k, msg] { guarded(k, *msg); });
    if (held.size() <= kHeldBeforeScene) return;
    const std::function<void()> oldest = std::move(held.front());
    held.pop_front();
    oldest();
    return;
  }
  guarded(k, *msg);
}

// A bad message (NaN, wrong lengths, a scene that does not validate) is reported and
// skipped: the node never crashes on its input.
template <class Msg>
void AnalyzerNode::guarded(std::size_t k, const Msg& msg) {
  analysis::SampleRecord& record = session_.record(k);
  try {
    feed(record, msg);
    if (record.end && record.com_end() > record.end->samples) {
      // The end came first and counted fewer samples than the stream has since given: not this stream's.
      ++health_.rejected_messages;
      ROS_ERROR("analyzer: rejected a /stream_end of %llu samples: the stream has given %llu",
                static_cast<unsigned long long>(record.end->samples),
                static_cast<unsigned long long>(record.com_end()));
      record.end.reset();
    }
    health_.last_stamp = std::max(health_.last_stamp, msg.header.stamp);
    usage_.last_data = std::chrono::steady_clock::now();
    if (!usage_.have_data) usage_.first_data = usage_.last_data, usage_.have_data = true;
  } catch (const std::exception& e) {  // any of them: a node never dies of its input
    ++health_.rejected_messages;
    ROS_ERROR_THROTTLE(5.0, "analyzer: skipped a bad telemetry message: %s", e.what());
  }
}

// A count no stream of this scene can reach (its replicas' whole streams) is no count: a
// damaged or forged status would make every unreceived sample a number from nowhere. A status
// that comes before the scene is held and judged when the scene comes.
bool AnalyzerNode::status_believable(std::uint64_t samples) {
  if (!session_.have_scenes()) return true;
  const double most = double(session_.replicas()) * double(core::SampleStream::samples_of(session_.record(0).scene()));
  if (double(samples) <= most) return true;
  ++health_.rejected_messages;
  ROS_ERROR_THROTTLE(5.0,
                     "analyzer: rejected a /status: samples = %llu, more than %zu replicas of this scene make (%.0f)",
                     static_cast<unsigned long long>(samples), session_.replicas(), most);
  return false;
}

void AnalyzerNode::on_status(const SimStatus& msg) {
  if (!status_believable(msg.samples)) return;
  health_.produced = msg.samples;
  if (msg.paused != health_.paused)
    ROS_INFO("analyzer: the stream %s", msg.paused ? "is paused: the record waits" : "goes on");
  health_.paused = msg.paused;
}

void AnalyzerNode::on_stream_end(std::size_t k, const StreamEnd& msg) {
  // A reset or a new scene ends the old stream while the next one starts: its end says nothing
  // of the record, which restarts with the new stream.
  if (msg.stop_reason == "reset" || msg.stop_reason == "new_scene") return;
  analysis::SampleRecord& record = session_.record(k);
  // An end that claims fewer samples than have come, or more than the scene's whole stream,
  // is not this stream's: it would refuse or cut a good record. (It may come before the last
  // batches, which travel on other connections, so more than have come is fine.)
  const double most = session_.has_scene(k) ? double(core::SampleStream::samples_of(record.scene())) : kNoBound;
  if (msg.samples < record.com_end() || double(msg.samples) > most) {
    ++health_.rejected_messages;
    ROS_ERROR_THROTTLE(5.0,
                       "analyzer: rejected a /stream_end: samples = %llu, where %llu have come and the scene "
                       "makes at most %.0f",
                       static_cast<unsigned long long>(msg.samples), static_cast<unsigned long long>(record.com_end()),
                       most);
    return;
  }
  record.end = stream_end_from_message(msg);
  record.flush();       // no batch follows the end: what waits for a lost one goes in now
  session_.end_news();  // analysed again, with what the end says, even if no sample follows
  if (record.end->collapsed && !session_.options().before_collapse)
    ROS_ERROR("analyzer: %s%s", session_.replicas() > 1 ? ("replica " + std::to_string(k) + ": ").c_str() : "",
              core::collapse_refusal(*record.end, "before_collapse:=true").c_str());
}

void AnalyzerNode::on_knobs(AnalyzerKnobsConfig& c, uint32_t /*level*/) {
  // All or nothing: a refused value leaves every knob as it was, and the server reports those.
  analysis::LiveSession::Schedule& schedule = session_.schedule();
  try {
    if (!(c.update_seconds >= 0.1 && c.update_seconds <= 3600.0))
      throw core::ConfigError("update_seconds = " + std::to_string(c.update_seconds) + ": allowed [0.1, 3600] wall s");
    if (!(c.max_duty >= 0.01 && c.max_duty <= 1.0))
      throw core::ConfigError("max_duty = " + std::to_string(c.max_duty) + ": allowed [0.01, 1]");
    session_.options().bands = parse_bands(c.bands);
    schedule.update_seconds = c.update_seconds;
    schedule.max_duty = c.max_duty;
  } catch (const core::ConfigError& e) {
    ROS_ERROR("analyzer: knobs refused, the analysis goes on unchanged: %s", e.what());
  }
  c.bands = bands_text();
  c.update_seconds = schedule.update_seconds;
  c.max_duty = schedule.max_duty;
}

std::string AnalyzerNode::bands_text() const {
  std::ostringstream text;
  for (const auto& [lo, hi] : session_.options().bands) text << (text.tellp() > 0 ? "," : "") << lo << ":" << hi;
  return text.str();
}

void AnalyzerNode::on_scene(std::size_t k, const SceneInfo& msg) {
  Source& source = sources_[k];
  const bool first_scene = !session_.have_scenes();  // a status held till now is judged after it
  const bool first_of_replica = !session_.has_scene(k);
  try {
    const core::Scene scene = scene_from_message(msg);
    const double dt = core::SampleStream::interval_of(scene);
    if (!(std::abs(msg.sample_interval - dt) <= 1e-12 * dt))
      throw core::ConfigError("sample_interval = " + std::to_string(msg.sample_interval) +
                              " is not the interval its scene streams at (" + std::to_string(dt) + ")");
    require_ros_time(scene);
    if (session_.take_scene(k, scene)) {
      // New physics (the simulator's knobs): its samples are another stream, fitted apart.
      if (k == 0) ROS_INFO("analyzer: a new segment (new physics): the record starts again");
      spectrogram_ = Spectrogram(kGridLowDecade, kGridBinsPerDecade);
    }
    if (first_of_replica) {
      // Only the channels the scene has: no plate fit in a thermal-wall scene, no x in 1D.
      if (scene.boundary.type == core::BoundaryType::VibratingPlate) {
        if (!out_.plate_fit) out_.plate_fit = pnh_.advertise<PlateFit>("plate_fit", 10, /*latch=*/true);
      } else {
        source.plate.shutdown();
        if (scene.boundary.type == core::BoundaryType::ThermalWall && !out_.thermal_fit)
          out_.thermal_fit = pnh_.advertise<ThermalFit>("thermal_fit", 10, /*latch=*/true);
      }
      if (scene.dimension < 2) source.horizontal.shutdown();
    }
    if (first_scene && !status_believable(health_.produced)) health_.produced = 0;
    const std::deque<std::function<void()>> held = std::move(source.before_scene);
    source.before_scene.clear();
    for (const auto& judge : held) judge();  // in the order they came
  } catch (const std::exception& e) {        // SceneError, or whatever a malformed message raises
    ++health_.rejected_messages;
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
    // The band's headline estimates under their schema names, as /analyzer/fit and the JSON have them.
    const analysis::BandFit& b = a.fits[0];
    std::string estimates;
    for (const auto& k : analysis::kBandEstimates) {
      if (&k.key != &core::keys::mu_hat && &k.key != &core::keys::omega_hat) continue;
      char one[96];
      std::snprintf(one, sizeof one, "%s%s %.4g +- %.2g", estimates.empty() ? "" : ", ", k.key.name,
                    (b.*k.member).value, (b.*k.member).error);
      estimates += one;
    }
    // With `partial`: its mu-hat, or why it has none yet (it needs several segments).
    std::string partial;
    if (b.partial) {
      const nlohmann::json j = analysis::partial_json(*b.partial, b.c_over_g, b.amplitude_scale);
      char one[200];
      if (b.partial->fit.ok)
        std::snprintf(one, sizeof one, "; partial mu_hat %.4g +- %.2g", j.at("mu_hat").get<double>(),
                      j.at("mu_hat_err").get<double>());
      else
        std::snprintf(one, sizeof one, "; partial: %s",
                      b.partial->message.substr(0, b.partial->message.find(':')).c_str());
      partial = one;
    }
    std::snprintf(line + n, sizeof line - std::size_t(n), "T = %.4g c/g: %s (band %g:%g)%s%s", a.sim_time_c_over_g,
                  estimates.c_str(), b.lo, b.hi,
                  b.free.model_ok().value_or(true) ? "" : "; the Langevin model is rejected here (see model_note)",
                  partial.c_str());
  }
  return line;
}

std::string AnalyzerNode::mixed_input() const {
  std::string said;
  for (const Source& s : sources_)
    if (s.com && s.com.getNumPublishers() > 1)
      said += (said.empty() ? "" : "; ") + std::to_string(s.com.getNumPublishers()) + " publishers on " +
              s.com.getTopic() + ": two streams would mix";
  if (!said.empty()) return said;
  // Replicas streaming past the ones analysed: a simulator run with more replicas than this
  // analyzer was told, whose merge would quietly leave some out.
  ros::master::V_TopicInfo topics;
  if (!ros::master::getTopics(topics)) return "";
  const auto published = [&topics](const std::string& name) {
    return std::any_of(topics.begin(), topics.end(),
                       [&name](const ros::master::TopicInfo& t) { return t.name == name; });
  };
  const auto replica_scene = [this](std::size_t k) {
    return ros::NodeHandle(nh_, kReplicaPrefix + std::to_string(k)).resolveName(kSceneTopic);
  };
  std::size_t streaming = sources_.size();
  while (streaming < std::size_t(kMaxReplicas) && published(replica_scene(streaming))) ++streaming;
  if (streaming == sources_.size()) return "";
  return "the simulator runs " + std::to_string(streaming) + " replicas (" + replica_scene(sources_.size()) +
         " is published), this analyzer replicas = " + std::to_string(sources_.size()) +
         ": set replicas:=" + std::to_string(streaming);
}

std::uint64_t AnalyzerNode::samples_behind() const {
  std::uint64_t end = 0;
  for (const auto& r : session_.records()) end += r.com_end();
  return health_.produced > end ? health_.produced - end : 0;
}

void AnalyzerNode::diagnose(diagnostic_updater::DiagnosticStatusWrapper& status) {
  usage_.last_diagnostics = std::chrono::steady_clock::now();
  const Health& h = health_;
  if (!h.missing_replicas.empty())
    status.summary(diagnostic_msgs::DiagnosticStatus::ERROR, "replicas missing:" + h.missing_replicas);
  else if (!h.mixed_input.empty())
    status.summary(diagnostic_msgs::DiagnosticStatus::ERROR, h.mixed_input);
  else if (h.refused)
    status.summary(diagnostic_msgs::DiagnosticStatus::ERROR, "the stream collapsed: not analysed");
  else if (h.failed_analyses > 0)
    status.summary(diagnostic_msgs::DiagnosticStatus::WARN, "analyses failed (see the log)");
  else if (h.steady == 0)
    status.summary(diagnostic_msgs::DiagnosticStatus::WARN, "not a steady state (see steady_note)");
  else if (h.rejected_messages > 0)
    status.summary(diagnostic_msgs::DiagnosticStatus::WARN, "bad messages rejected");
  else if (session_.gaps() > 0)
    status.summary(diagnostic_msgs::DiagnosticStatus::WARN, "samples lost in gaps");
  else
    status.summary(diagnostic_msgs::DiagnosticStatus::OK, session_.have_scenes() ? "analysing" : "waiting for /scene");
  status.add("steady", h.steady == 1 ? "true" : h.steady == 0 ? "false" : "unknown");
  status.add("rejected_messages", h.rejected_messages);
  status.add("failed_analyses", h.failed_analyses);
  status.add("replicas", session_.replicas());
  status.add("gaps", session_.gaps());
  status.add("lost_samples", session_.lost_samples());
  status.add("record_samples", session_.size());
  status.add("samples_behind", samples_behind());  // made by the simulator, not yet received
  status.add("analyses", usage_.analyses);
}

nlohmann::json AnalyzerNode::usage() const {
  const double process = (core::process_usage() - usage_.process_start).cpu_seconds;
  const double main = (core::this_thread_usage() - usage_.main_start).cpu_seconds;
  nlohmann::json j;
  j["data_wall_seconds"] =
      usage_.have_data ? std::chrono::duration<double>(usage_.last_data - usage_.first_data).count() : 0.0;
  j["process_cpu_seconds"] = process;
  j["analysis_cpu_seconds"] = usage_.analysis_cpu;
  j["ingest_cpu_seconds"] = main - usage_.analysis_cpu;  // callbacks: deserialise, check, store
  j["receive_cpu_seconds"] = process - main;             // roscpp's threads: the socket reads
  j["analyses"] = usage_.analyses;
  return j;
}

void AnalyzerNode::analyze() {
  const nlohmann::json used = usage();  // before this analysis: the last one's is the stream's
  const double cpu0 = core::this_thread_usage().cpu_seconds;
  const ros::Time stamp = health_.last_stamp;  // the clock's, which goes forward across segments
  // Two producers on one topic set interleave two streams' indices, and replicas left out
  // would go unsaid: no analysis of either.
  const std::string mixed = mixed_input();
  if (!mixed.empty() && mixed != health_.mixed_input)
    ROS_ERROR("analyzer: %s; nothing is analysed until that is mended", mixed.c_str());
  health_.mixed_input = mixed;
  analysis::RecordAnalysis whole;
  if (mixed.empty()) {
    whole = session_.analyze();
  } else {
    whole.refused = true;
    whole.message = mixed + "; not analysed";
  }
  // The pace over the last wall seconds: a knob or a pause changes it.
  session_.mark_pace(std::chrono::steady_clock::now());
  const analysis::SampleRecord& lead = session_.record(0);
  ProgressContext context;
  context.record_samples = session_.size();
  context.record_time = double(session_.size()) * lead.dt();
  context.segments = session_.segments();
  context.pace_time_per_s = session_.pace_time_per_s();
  context.c_over_g_guess = session_.c_over_g_guess();
  const double cg = whole.sim_time_c_over_g > 0.0 ? whole.sim_time / whole.sim_time_c_over_g : context.c_over_g_guess;
  context.pace_c_over_g_per_s = cg > 0.0 ? context.pace_time_per_s / cg : 0.0;
  FitProgress progress = progress_message(whole, context);
  progress.header.stamp = stamp;
  out_.progress.publish(progress);
  last_line_ = console_line(whole, progress, forecast_text(progress, context));
  ROS_INFO("analyzer: %s", last_line_.c_str());
  const int steady = progress.steady;
  health_.refused = whole.refused;
  if (steady == 0 && health_.steady != 0) ROS_WARN("analyzer: %s", progress.steady_note.c_str());
  health_.steady = steady;
  publish(whole, progress, stamp);
  if (!summary_file_.empty()) write_summary(whole, used);
  health_.summarised_rejections = health_.rejected_messages;
  usage_.analysis_cpu += core::this_thread_usage().cpu_seconds - cpu0;
  ++usage_.analyses;
}

void AnalyzerNode::publish(const analysis::RecordAnalysis& whole, const FitProgress& progress, const ros::Time& stamp) {
  // Each band's fit, only where it has one: no NaN for rqt_plot's autoscale to meet.
  for (std::size_t k = 0; k < whole.fits.size(); ++k) {
    std::optional<LangevinFit> fit = fit_message(whole, k);
    if (!fit) continue;
    fit->header.stamp = stamp;
    if (k == 0) {
      out_.fit.publish(*fit);
      continue;
    }
    // Latched: a fit that goes out before a subscriber has connected (the final analysis's,
    // after a short run) still reaches it. A band the knobs added is advertised with its first fit.
    while (out_.band_fits.size() < k)
      out_.band_fits.push_back(
          pnh_.advertise<LangevinFit>("band" + std::to_string(out_.band_fits.size() + 2) + "_fit", 10, /*latch=*/true));
    out_.band_fits[k - 1].publish(*fit);
  }
  // The spectrogram's column is kept whoever listens (one per analysis, cheap); the arrays and
  // the image are built only for a subscriber.
  spectrogram_.add(display_grid(whole).P, progress.fitted ? whole.fits.front().omega_hat.value : std::nan(""));
  if (out_.spectrum.getNumSubscribers() > 0) {  // no work for topics nobody subscribes to
    Spectrum s = spectrum_message(whole, max_ordinates_);
    s.header.stamp = stamp;
    out_.spectrum.publish(s);
  }
  if (out_.spectrogram.getNumSubscribers() > 0) {
    sensor_msgs::Image img = spectrogram_.image();
    img.header.stamp = stamp;
    out_.spectrogram.publish(img);
  }
  if (whole.plate && out_.plate_fit) {
    PlateFit p = plate_fit_message(*whole.plate, whole.dimension);
    p.replicas = static_cast<uint32_t>(whole.replicas);
    p.header.stamp = stamp;
    out_.plate_fit.publish(p);
  }
  if (std::optional<PartialFit> p = partial_fit_message(whole); p && out_.partial_fit) {
    p->header.stamp = stamp;
    out_.partial_fit.publish(*p);
  }
  if (whole.thermal && out_.thermal_fit) {
    ThermalFit t = thermal_fit_message(*whole.thermal, whole.dimension);
    t.replicas = static_cast<uint32_t>(whole.replicas);
    t.header.stamp = stamp;
    out_.thermal_fit.publish(t);
  }
  if (session_.size() > session_.options().last &&
      (out_.window_fit.getNumSubscribers() > 0 || out_.window_spectrum.getNumSubscribers() > 0)) {
    const analysis::RecordAnalysis win = session_.analyze(/*window=*/true);
    if (std::optional<LangevinFit> wf = fit_message(win)) {
      wf->header.stamp = stamp;
      out_.window_fit.publish(*wf);
    }
    if (out_.window_spectrum.getNumSubscribers() > 0) {
      Spectrum s = spectrum_message(win, max_ordinates_);
      s.header.stamp = stamp;
      out_.window_spectrum.publish(s);
    }
  }
}

void AnalyzerNode::write_summary(const analysis::RecordAnalysis& whole, const nlohmann::json& used) const {
  nlohmann::json j = analysis::to_json(whole);
  j["rejected_messages"] = health_.rejected_messages;
  j["failed_analyses"] = health_.failed_analyses;
  // Every sample the simulator made, counted once: received, lost in a gap, or not (yet)
  // arrived after the newest one received (the stream's end, cut off by a stall).
  // Replicas: summed over them (the simulator's status counts all replicas' samples).
  std::uint64_t received = 0, lost = 0, com_end = 0;
  for (const analysis::SampleRecord& r : session_.records())
    received += r.com_received(), lost += r.com_lost(), com_end += r.com_end();
  const std::uint64_t produced = health_.produced;
  j["produced_samples"] = std::max(produced, com_end);
  j["com_received_samples"] = received;
  j["com_lost_samples"] = lost;
  j["unreceived_samples"] = produced > com_end ? produced - com_end : 0;
  j["segment_length"] = whole.segment_length;
  j["record_samples"] = session_.size();  // analyze_bag --window this many: the same fit
  j["analyzer_usage"] = used;
  write_output_file(summary_file_, j.dump() + "\n");  // replaced whole: never read half-written
}

void AnalyzerNode::analyze_guarded() {
  const auto started = std::chrono::steady_clock::now();
  try {
    analyze();
  } catch (const std::exception& e) {
    // The record is the data, not this analysis: the node goes on and analyses again later.
    ++health_.failed_analyses;
    ROS_ERROR_THROTTLE(10.0, "analyzer: an analysis failed and was skipped: %s", e.what());
  }
  session_.analysed(started, std::chrono::steady_clock::now());
  updater_.force_update();
}

void AnalyzerNode::say_missing_replicas() {
  // Some replicas' scenes came and others not: the simulator runs fewer replicas than this
  // analyzer waits for, and nothing would ever be analysed. Said once, loudly.
  std::string missing;
  bool any = false;
  for (std::size_t k = 0; k < sources_.size(); ++k) {
    any = any || session_.has_scene(k);
    if (!session_.has_scene(k)) missing += " " + sources_[k].scene.getTopic();
  }
  if (!any) return;
  health_.missing_replicas = missing;
  ROS_ERROR(
      "analyzer: replicas = %zu, but no scene on%s after %.0f s: does the simulator run %zu replicas? "
      "Nothing is analysed until every replica streams",
      sources_.size(), missing.c_str(), kMissingReplicaSeconds, sources_.size());
  updater_.force_update();
}

int AnalyzerNode::run() {
  ros::CallbackQueue& queue = *ros::getGlobalCallbackQueue();
  const auto started = std::chrono::steady_clock::now();
  while (ros::ok() && !core::stop_requested()) {
    // Wait for telemetry rather than poll every 2 ms: a third fewer context switches over a
    // streamed run (docs/performance.md), and no wake-ups at all while nothing arrives.
    queue.callAvailable(ros::WallDuration(kWaitSeconds));
    const auto now = std::chrono::steady_clock::now();
    if (health_.missing_replicas.empty() && !session_.have_scenes() &&
        std::chrono::duration<double>(now - started).count() > kMissingReplicaSeconds)
      say_missing_replicas();
    if (session_.restarted()) ROS_INFO("analyzer: a new segment (reset): the record starts again");
    const double idle = std::chrono::duration<double>(now - usage_.last_data).count();
    if (session_.due(now, idle)) analyze_guarded();
    // On wall time, not the updater's ROS time: a paused or absent /clock must not silence
    // what the input did since the last analysis (a rejected message).
    if (now - usage_.last_diagnostics >= std::chrono::seconds(1)) updater_.force_update();
  }
  // Asked to stop: feed what is queued or still in the sockets, then analyse it all once
  // more (published and in the summary file) before roscpp shuts down.
  const auto drain_end = std::chrono::steady_clock::now() + std::chrono::duration<double>(kDrainSeconds);
  while (ros::ok() && std::chrono::steady_clock::now() < drain_end) {
    const std::uint64_t before = session_.end();
    queue.callAvailable(ros::WallDuration(kWaitSeconds));
    if (queue.isEmpty() && session_.end() == before) break;
  }
  // Also when a stream ended too short to analyse (a run stopped before its first samples):
  // the summary file then says why ("fewer than 64 samples") instead of not being there.
  // And when a message was rejected after the last analysis: the summary counts it too.
  if (session_.have_scenes() &&
      (!session_.analysed_all() || usage_.analyses == 0 || health_.rejected_messages != health_.summarised_rejections))
    analyze_guarded();
  if (session_.have_scenes()) ROS_INFO("analyzer: final: %s", last_line_.c_str());
  if (!session_.have_scenes() && !health_.missing_replicas.empty() && !summary_file_.empty()) {
    analysis::RecordAnalysis none;  // the summary says why there is no analysis
    none.refused = true;
    none.message = "replicas missing:" + health_.missing_replicas + ": not analysed";
    write_summary(none, usage());
  }
  ros::shutdown();
  return 0;
}

}  // namespace granular_langevin::ros_wrappers
