// A bare pass over a telemetry bag: every com and plate message read through rosbag::View and
// deserialised, nothing analysed. The floor analyze_bag's throughput is measured against
// (scripts/bench_analysis). Prints one JSON line: samples, wall seconds, samples per second.
#include <rosbag/bag.h>
#include <rosbag/view.h>

#include <chrono>
#include <cstdio>
#include <string>
#include <vector>

#include "granular_langevin/ComTelemetry.h"
#include "granular_langevin/PlateTelemetry.h"

int main(int argc, char** argv) {
  if (argc != 2) {
    std::fprintf(stderr, "usage: bench_bag_pass BAG\n");
    return 2;
  }
  const auto t0 = std::chrono::steady_clock::now();
  rosbag::Bag bag(argv[1], rosbag::bagmode::Read);
  rosbag::View view(bag, rosbag::TopicQuery(std::vector<std::string>{"/telemetry/com", "/telemetry/plate"}));
  std::size_t samples = 0;
  double checksum = 0.0;  // so the compiler keeps the reads
  for (const rosbag::MessageInstance& m : view) {
    if (auto c = m.instantiate<granular_langevin::ComTelemetry>()) {
      samples += c->Z.size();
      checksum += c->Z.empty() ? 0.0 : c->Z.back();
    } else if (auto p = m.instantiate<granular_langevin::PlateTelemetry>()) {
      checksum += p->phase.empty() ? 0.0 : p->phase.back();
    }
  }
  const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  std::printf("{\"samples\": %zu, \"wall_seconds\": %.4f, \"samples_per_second\": %.4g, \"checksum\": %.6g}\n", samples,
              wall, double(samples) / wall, checksum);
  return 0;
}
