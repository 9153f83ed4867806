#include "granular_langevin/analysis/live_session.hpp"

#include <algorithm>
#include <cmath>

namespace granular_langevin::analysis {

namespace {
constexpr double kPaceSeconds = 20.0;  // the record's pace is measured over this much wall time [wall s]
}  // namespace

LiveSession::LiveSession(std::size_t replicas, AnalysisOptions options, Schedule schedule)
    : options_(std::move(options)), schedule_(schedule), records_(replicas), has_scene_(replicas, false) {}

bool LiveSession::take_scene(std::size_t k, const core::Scene& scene) {
  SampleRecord& record = records_.at(k);
  const bool new_physics = has_scene_[k] && core::scene_to_yaml(scene) != core::scene_to_yaml(record.scene());
  if (new_physics) {
    if (k == 0) ++segments_;
    record = SampleRecord();
    pace_points_.clear();
    analysed_end_ = 0;
  }
  if (!has_scene_[k] || new_physics) {
    // One plan for the replicas of one physics, decided by replica 0: their segments share one
    // grid. New physics (whichever replica hears of it first) has its own c/g, so a new plan.
    const std::string identity = replica_identity(scene);
    if (!plan_ || identity != plan_scene_) plan_ = std::make_shared<SegmentPlan>(), plan_scene_ = identity;
    record.configure(options_, plan_, k == 0);
  }
  record.set_scene(scene);
  if (!has_scene_[k] && k == 0) segments_ = std::max<std::uint32_t>(segments_, 1);
  has_scene_[k] = true;
  return new_physics;
}

bool LiveSession::have_scenes() const {
  return std::all_of(has_scene_.begin(), has_scene_.end(), [](bool b) { return b; });
}

std::size_t LiveSession::size() const {
  std::size_t n = records_.front().size();
  for (const auto& r : records_) n = std::min(n, r.size());
  return n;
}

std::uint64_t LiveSession::end() const {
  std::uint64_t e = records_.front().first_index() + records_.front().size();
  for (const auto& r : records_) e = std::min<std::uint64_t>(e, r.first_index() + r.size());
  return e;
}

std::uint64_t LiveSession::gaps() const {
  std::uint64_t n = 0;
  for (const auto& r : records_) n += r.gaps();
  return n;
}

std::uint64_t LiveSession::lost_samples() const {
  std::uint64_t n = 0;
  for (const auto& r : records_) n += r.lost_samples();
  return n;
}

RecordAnalysis LiveSession::analyze(bool window) const {
  AnalysisOptions o = options_;
  if (!window) o.last = 0;
  return records_.size() == 1 ? analyze_record(records_.front(), o) : analyze_replicas(records_, o);
}

double LiveSession::c_over_g_guess() const {
  const SampleRecord& r = records_.front();
  if (!r.accumulator() || !have_scenes()) return 0.0;
  return std::sqrt(2.0 * r.accumulator()->mean_E_K() / r.scene().mass) / r.scene().gravity;
}

bool LiveSession::restarted() {
  // Stream indices, not sizes: a record that restarted can be as long as at the last analysis.
  if (end() >= analysed_end_) return false;
  ++segments_;
  pace_points_.clear();
  analysed_end_ = end();
  return true;
}

bool LiveSession::due(Clock::time_point now, double idle) const {
  if (!have_scenes()) return false;
  const std::uint64_t e = end();
  if (e == analysed_end_ && !end_news_) return false;  // nothing new, and no news of the end
  // Every update_every samples (an analysis costs the same however long the record) or
  // update_seconds within the duty budget, and whatever is there once the data stop.
  // The first analysis as soon as samples come: the first numbers early.
  const bool cadence =
      !any_analysis_ || std::chrono::duration<double>(now - last_analysis_).count() >= schedule_.update_seconds;
  const bool due = ((e >= analysed_end_ + schedule_.update_every || cadence) && now >= next_analysis_) ||
                   idle > schedule_.idle_seconds;
  return due && (size() >= 64 || cadence);
}

void LiveSession::analysed(Clock::time_point started, Clock::time_point finished) {
  analysed_end_ = end();
  end_news_ = false;
  any_analysis_ = true;
  last_analysis_ = started;
  // An analysis that took D wall seconds is followed by D (1 / max_duty - 1) without one.
  next_analysis_ = started + std::chrono::duration_cast<Clock::duration>((finished - started) / schedule_.max_duty);
}

void LiveSession::mark_pace(Clock::time_point now) {
  const SampleRecord& lead = records_.front();
  pace_points_.emplace_back(now, lead.t_first() + double(size()) * lead.dt());
  while (pace_points_.size() > 2 && std::chrono::duration<double>(now - pace_points_[1].first).count() > kPaceSeconds)
    pace_points_.pop_front();
}

double LiveSession::pace_time_per_s() const {
  if (pace_points_.size() < 2) return 0.0;
  const double wall = std::chrono::duration<double>(pace_points_.back().first - pace_points_.front().first).count();
  return wall > 0.0 ? (pace_points_.back().second - pace_points_.front().second) / wall : 0.0;
}

}  // namespace granular_langevin::analysis
