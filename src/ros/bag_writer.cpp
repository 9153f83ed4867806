#include "granular_langevin/ros/bag_writer.hpp"

#include <rosbag/bag.h>

#include <chrono>

#include "granular_langevin/core/sample_stream.hpp"
#include "granular_langevin/ros/telemetry.hpp"

namespace granular_langevin::ros_wrappers {

nlohmann::json write_bag(const core::Scene& scene, const std::string& path,
                         std::size_t samples_per_message, const std::atomic<bool>& stop) {
  const auto wall0 = std::chrono::steady_clock::now();
  core::SampleStream stream(scene);
  rosbag::Bag bag(path, rosbag::bagmode::Write);
  const std::string root = "/";
  std::vector<core::Sample> batch;
  std::uint64_t messages = 0;
  while (!stream.done() && !stop.load()) {
    batch.clear();
    const std::uint64_t first = stream.next_index();
    if (stream.produce(samples_per_message, batch) == 0) break;
    const TelemetryBatch b = to_messages(batch, first, stream.interval(), stream.channels());
    const ros::Time t = b.com.header.stamp;
    bag.write(root + kComTopic, t, b.com);
    if (b.horizontal) bag.write(root + kHorizontalTopic, t, *b.horizontal);
    if (b.plate) bag.write(root + kPlateTopic, t, *b.plate);
    ++messages;
  }
  bag.close();
  const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - wall0).count();
  nlohmann::json j = core::stream_summary(stream, wall);
  j["bag"] = path;
  j["messages"] = messages;
  j["interrupted"] = stop.load();
  return j;
}

}  // namespace granular_langevin::ros_wrappers
