#include <gtest/gtest.h>

#include <sys/resource.h>
#include <tuple>

#include <fstream>
#include <string>

#include "granular_langevin/core/engine/engine2d.hpp"
#include "granular_langevin/core/platform/memory_limit.hpp"
#include "granular_langevin/core/scene.hpp"

namespace core = granular_langevin::core;

namespace {
const char* kGood = R"(
dimension: 1
N: 10
restitution: 0.9
duration: 100
boundary: {type: vibrating_plate, Gamma: 10, omega: 2}
)";

std::string error_of(const std::string& yaml) {
  try {
    core::load_scene_yaml(yaml, "t.yaml");
  } catch (const core::SceneError& e) {
    return e.what();
  }
  return "";
}

std::string replace(std::string s, const std::string& from, const std::string& to) {
  s.replace(s.find(from), from.size(), to);
  return s;
}
}  // namespace

TEST(Scene, GoodSceneDerivesThePlateAmplitude) {
  const core::Scene s = core::load_scene_yaml(kGood);
  EXPECT_EQ(s.N, 10);
  EXPECT_DOUBLE_EQ(s.boundary.amplitude, 10.0 / 4.0);  // A0 = Gamma g / omega^2
  EXPECT_DOUBLE_EQ(s.boundary.restitution, 1.0);
}

TEST(Scene, EveryBadValueNamesItsKeyAndRange) {
  EXPECT_NE(error_of(replace(kGood, "N: 10", "N: 0")).find("'N'"), std::string::npos);
  EXPECT_NE(error_of(replace(kGood, "N: 10", "N: 2.5")).find("integer"), std::string::npos);
  const std::string r = error_of(replace(kGood, "restitution: 0.9", "restitution: 1.2"));
  EXPECT_NE(r.find("'restitution'"), std::string::npos);
  EXPECT_NE(r.find("(0, 1]"), std::string::npos);
  EXPECT_NE(error_of(replace(kGood, "restitution: 0.9", "restitution: .nan")).find("restitution"), std::string::npos);
  EXPECT_NE(error_of(replace(kGood, "Gamma: 10", "Gamma: -1")).find("'boundary.Gamma'"), std::string::npos);
  EXPECT_NE(error_of(replace(kGood, "Gamma: 10", "Gamma: 0")).find("'boundary.Gamma'"), std::string::npos);
  EXPECT_NE(error_of(std::string(kGood) + "colour: red\n").find("'colour' is not a known key"), std::string::npos);
  EXPECT_NE(error_of(replace(kGood, "omega: 2", "omega: 2, temperature: 2"))
                .find("'boundary.temperature' is not a known key"),
            std::string::npos);  // a plate scene takes no thermal-wall keys
  EXPECT_NE(error_of(replace(kGood, "omega: 2", "amplitude: 1, omega: 2")).find("exactly two"), std::string::npos);
  EXPECT_NE(error_of(replace(kGood, "duration: 100", "")).find("'duration' is required"), std::string::npos);
  EXPECT_NE(error_of("[1, 2]").find("map"), std::string::npos);
}

TEST(Scene, LengthScalesBeyondWhatADoubleResolvesAreRefused) {
  // Lambda d, A0 and L above kResolvedHeight d (7.0e11): positions there resolve d worse than
  // 1e-2. Lambda = 1e20 used to hang in the 2D cell cut (lo + d == lo at those heights).
  const std::string thermal =
      "dimension: 2\nN: 50\nL_hat: 10\nrestitution: 0.9\nduration: 10\n"
      "boundary: {type: thermal_wall, Lambda: 1e20}\n";
  const std::string lam = error_of(thermal);
  EXPECT_NE(lam.find("'boundary.Lambda'"), std::string::npos) << lam;
  EXPECT_NE(lam.find("allowed up to 7.03687e+11 d"), std::string::npos) << lam;
  EXPECT_NE(error_of(replace(thermal, "Lambda: 1e20", "temperature: 1e12")).find("'boundary.temperature'"),
            std::string::npos);
  EXPECT_EQ(error_of(replace(thermal, "Lambda: 1e20", "Lambda: 1e11")), "");
  const std::string amp = error_of(replace(kGood, "Gamma: 10, omega: 2", "amplitude: 1e12, omega: 1e-6"));
  EXPECT_NE(amp.find("'boundary.amplitude' gives A0 = 1e+12 d"), std::string::npos) << amp;
  EXPECT_NE(error_of(replace(kGood, "Gamma: 10", "Gamma: 1e13")).find("'boundary.Gamma'"), std::string::npos);
  EXPECT_NE(error_of(replace(thermal, "L_hat: 10", "L_hat: 1e12"))
                .find("'L_hat' = 1e12 is outside the allowed range [1, 7.03687e+11]"),
            std::string::npos);
}

TEST(Scene, YamlRoundTripGivesTheSameScene) {
  for (const char* path : {"config/scenes/vibrated_1d_fig3.yaml", "config/scenes/thermal_2d_fig6.yaml",
                           "config/scenes/vibrated_2d.yaml", "config/scenes/thermal_1d_equilibrium.yaml"}) {
    const core::Scene a = core::load_scene_file(path);
    const core::Scene b = core::load_scene_yaml(core::scene_to_yaml(a), "round trip");
    EXPECT_EQ(core::scene_to_yaml(a), core::scene_to_yaml(b)) << path;
    EXPECT_EQ(a.boundary.omega, b.boundary.omega) << path;
    EXPECT_EQ(a.boundary.amplitude, b.boundary.amplitude) << path;
    EXPECT_EQ(a.width, b.width) << path;
    EXPECT_EQ(a.initial_temperature, b.initial_temperature) << path;
  }
}

TEST(Scene, AnNTooLargeForTheMemoryIsRefusedBeforeTheEngineAllocates) {
  // The check itself: the message names N and the largest N that fits.
  EXPECT_NO_THROW(core::require_memory(1000, 100.0, "2D disks", 1e6));
  try {
    core::require_memory(1000000, 100.0, "2D disks", 1e6);
    ADD_FAILURE() << "1e8 bytes passed a 1e6-byte limit";
  } catch (const core::SceneError& e) {
    EXPECT_NE(std::string(e.what()).find("'N' = 1000000"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("allowed range here [1, 10000]"), std::string::npos) << e.what();
  }
  // And an engine under an address-space ulimit a little above what the process holds now:
  // N = 1e7 disks (~3.4 GB) is refused with a SceneError, not a bad_alloc part-way through.
  rlimit saved{};
  ASSERT_EQ(getrlimit(RLIMIT_AS, &saved), 0);
  std::ifstream status("/proc/self/status");
  double vm_kb = 0.0;
  for (std::string line; std::getline(status, line);)
    if (line.rfind("VmSize:", 0) == 0) vm_kb = std::stod(line.substr(7));
  ASSERT_GT(vm_kb, 0.0);
  rlimit tight = saved;
  tight.rlim_cur = static_cast<rlim_t>(vm_kb * 1024.0 + 512e6);
  if (saved.rlim_cur != RLIM_INFINITY && tight.rlim_cur > saved.rlim_cur) GTEST_SKIP() << "ulimit -v already tighter";
  ASSERT_EQ(setrlimit(RLIMIT_AS, &tight), 0);
  EXPECT_LE(core::memory_limit_bytes(), double(tight.rlim_cur));
  core::Scene s = core::load_scene_yaml(
      "{dimension: 2, N: 10000000, L_hat: 10000, restitution: 0.9, duration: 1, "
      "boundary: {type: thermal_wall, Lambda: 1000}}");
  std::string error;
  try {
    core::Engine2D engine(s);
  } catch (const core::SceneError& e) {
    error = e.what();
  } catch (const std::bad_alloc&) {
    error = "bad_alloc";
  }
  setrlimit(RLIMIT_AS, &saved);
  EXPECT_NE(error.find("'N' = 10000000: 2D disks need about"), std::string::npos) << error;
}

TEST(Scene, AmbiguousYamlIsRefusedNotReadOneWay) {
  // yaml-cpp keeps the first of two equal keys and ignores a second document: the scene that
  // runs would not be the one the file shows.
  const std::string twice = error_of(std::string(kGood) + "N: 1000000000000\n");
  EXPECT_NE(twice.find("'N' is given twice"), std::string::npos) << twice;
  const std::string docs = error_of(std::string(kGood) + "---\nN: 3\n");
  EXPECT_NE(docs.find("holds 2 YAML documents"), std::string::npos) << docs;
  // A sequence or a map as a key threw yaml-cpp's TypedBadConversion out of the parser.
  const std::string seq = error_of(std::string(kGood) + "? [1, 2]\n: 3\n");
  EXPECT_NE(seq.find("'(a sequence used as a key)' is not allowed"), std::string::npos) << seq;
  const std::string nested = error_of(replace(kGood, "omega: 2}", "omega: 2, {a: 1}: 2}"));
  EXPECT_NE(nested.find("'boundary.(a map used as a key)'"), std::string::npos) << nested;
  // The value as written: 1.0000001 is not shown as "1".
  const std::string r = error_of(replace(kGood, "restitution: 0.9", "restitution: 1.0000001"));
  EXPECT_NE(r.find("'restitution' = 1.0000001 is outside the allowed range (0, 1]"), std::string::npos) << r;
}

TEST(Scene, AQuotedNumberIsTextAndRefusedWhereANumberIsExpected) {
  for (const auto& [from, to, key] : {std::tuple{"N: 10", "N: '10'", "'N'"}, std::tuple{"N: 10", "N: \"10\"", "'N'"},
                                      std::tuple{"N: 10", "N: !!str 10", "'N'"},
                                      std::tuple{"restitution: 0.9", "restitution: '0.9'", "'restitution'"}}) {
    const std::string e = error_of(replace(kGood, from, to));
    EXPECT_NE(e.find(key), std::string::npos) << to << ": " << e;
    EXPECT_NE(e.find("is text (quoted or !!str), not a number"), std::string::npos) << to << ": " << e;
  }
  EXPECT_EQ(error_of(kGood), "");  // the same numbers unquoted
}

TEST(Scene, DerivedAndUnitValuesThatOverflowAreRefused) {
  // omega = 1e300 made A0 = Gamma g / omega^2 underflow to 0 (a run with no events, rc 0).
  const std::string a0 = error_of(replace(kGood, "omega: 2", "omega: 1e300"));
  EXPECT_NE(a0.find("'boundary.Gamma' / amplitude / omega: the two given make amplitude = 0"), std::string::npos) << a0;
  const std::string w = error_of(replace(kGood, "Gamma: 10, omega: 2", "Gamma: 1e300, amplitude: 1e-300"));
  EXPECT_NE(w.find("make omega = inf"), std::string::npos) << w;
  // mass 1e300 gave null averages (energies overflow); the unit scales are bounded.
  const std::string m = error_of(std::string(kGood) + "mass: 1e300\n");
  EXPECT_NE(m.find("'mass' = 1e300 is outside the allowed range [1e-30, 1e+30]"), std::string::npos) << m;
  EXPECT_EQ(error_of(std::string(kGood) + "mass: 1e-20\ndiameter: 1e20\n"), "");
  // A wall at 1e-300: 93 M events reaching t = 1.7e-144, unflagged.
  const std::string cold =
      "dimension: 2\nN: 5\nL_hat: 10\nrestitution: 0.9\nduration: 10\n"
      "boundary: {type: thermal_wall, temperature: 1e-300}\n";
  const std::string t = error_of(cold);
  EXPECT_NE(t.find("'boundary.temperature' gives Lambda = k T0 / (m g d) = 1e-300; allowed from 1e-06"),
            std::string::npos)
      << t;
  EXPECT_EQ(error_of(replace(cold, "temperature: 1e-300", "Lambda: 1e-6")), "");
}

TEST(Scene, OnlyARegularFileOfBoundedSizeIsRead) {
  for (const char* path : {"/dev/zero", "/tmp", "/nonexistent.yaml"}) {
    try {
      core::load_scene_file(path);
      ADD_FAILURE() << path << " was read as a scene";
    } catch (const core::SceneError& e) {
      EXPECT_EQ(std::string(e.what()).rfind(path, 0), 0u) << e.what();  // names the path first
    }
  }
  const std::string big = ::testing::TempDir() + "big.yaml";
  {
    std::ofstream out(big);
    out << kGood << "# " << std::string(core::kMaxSceneBytes, 'x') << "\n";
  }
  try {
    core::load_scene_file(big);
    ADD_FAILURE() << "a 1 MiB scene file was read";
  } catch (const core::SceneError& e) {
    EXPECT_NE(std::string(e.what()).find("a scene file holds at most 1048576"), std::string::npos) << e.what();
  }
}
