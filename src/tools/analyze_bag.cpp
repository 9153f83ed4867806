// analyze_bag IN.bag [MORE.bag ...] [--json] [--band LO:HI]... [--window N]: the analyzer's
// estimators, offline, one message at a time; several bags of one scene (different seeds) are
// merged as replicas.
#include <CLI/CLI.hpp>

#include <iostream>

#include "cli_support.hpp"
#include "granular_langevin/ros/bag_io.hpp"

int main(int argc, char** argv) {
  namespace an = granular_langevin::analysis;
  CLI::App app{"Analyse a granular_langevin telemetry bag (same estimators as the analyzer node)"};
  std::vector<std::string> paths;
  std::vector<std::string> bands;
  bool json = false, spectrum = false, hann = false;
  long long window = 0;
  long long segment_length = 0;
  app.add_option("bags", paths,
                 "bag(s) recorded by the launch files or by simulate --bag; several "
                 "bags of one scene with different seeds are merged as replicas")
      ->required();
  app.add_option("--band", bands, "fit band LO:HI in omega-hat (repeatable; default 0.2:8 and 0.5:20)");
  app.add_option("--window", window, "analyse only the last N samples")
      ->check(granular_langevin::tools::whole_number(64, 1LL << 53));
  app.add_option("--segment-length", segment_length,
                 "samples per periodogram segment (Bartlett mean over the stream's segments); 0: from the "
                 "lowest band edge")
      ->check(granular_langevin::tools::whole_number(0, 1LL << 24));
  app.add_flag("--json", json, "print one JSON object");
  app.add_flag("--hann", hann, "Hann taper before the periodogram (less leakage at high frequency)");
  app.add_flag("--spectrum", spectrum, "include the log-binned display spectrum (key spectrum)");
  bool before_collapse = false, gle = false, partial = false;
  app.add_flag("--gle", gle,
               "also fit the generalised Langevin equation (one exponential memory) in every band, with its "
               "likelihood ratio against the Markovian fit (key fits[i].gle)");
  app.add_flag("--partial", partial,
               "also fit the Langevin model in every band to the part of Z that E_K does not explain (the partial "
               "spectrum of Z given E_K; key fits[i].partial)");
  app.add_flag("--before-collapse", before_collapse,
               "analyse a stream that ended in inelastic collapse (the samples before it; refused by default)");
  if (const int status = granular_langevin::tools::parse_arguments(app, argc, argv); status >= 0) return status;
  if (segment_length > 0 && segment_length < 64) {
    std::cerr << "analyze_bag: --segment-length " << segment_length << ": 0 (automatic) or at least 64 samples\n";
    return 2;
  }
  granular_langevin::tools::quiet_rosbag();
  try {
    an::AnalysisOptions options;
    if (!bands.empty()) options.bands.clear();
    for (const auto& b : bands) options.bands.push_back(an::parse_band(b));
    options.last = static_cast<std::size_t>(window);
    options.hann = hann;
    options.segment_length = static_cast<std::size_t>(segment_length);
    options.before_collapse = before_collapse;
    options.gle = gle;
    options.partial = partial;
    const an::RecordAnalysis a = granular_langevin::ros_wrappers::analyze_bags(paths, options);
    if (a.refused) {
      std::cerr << "analyze_bag: " << a.message << "\n";
      return 2;
    }
    if (a.steady.steady && !*a.steady.steady) std::cerr << "analyze_bag: " << a.steady.note << "\n";
    if (a.unverified_samples > 0)
      std::cerr << "analyze_bag: " << a.unverified_samples << " samples after the last verified batch (a recording "
                << "cut short, reindexed) are left out: the analysis is of the verified batches before them\n";
    nlohmann::json j = an::to_json(a);
    if (spectrum) j["spectrum"] = an::spectrum_json(a);
    if (json)
      std::cout << j.dump() << "\n";
    else
      for (const auto& [key, value] : j.items()) std::cout << key << ": " << value << "\n";
    if (!a.ok && a.fits.empty()) {
      std::cerr << "analyze_bag: " << a.message << "\n";
      return 3;
    }
    for (const an::BandFit& b : a.fits) {
      if (!b.free.ok) {
        std::cerr << "analyze_bag: band " << b.lo << ":" << b.hi << ": " << b.free.message << "\n";
        return 3;
      }
    }
  } catch (const std::exception& e) {
    std::cerr << "analyze_bag: " << e.what() << "\n";
    return 2;
  }
  return 0;
}
