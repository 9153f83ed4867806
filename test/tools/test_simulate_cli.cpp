// The batch CLI contract: `simulate SCENE.yaml --json` prints one JSON object with the keys
// other tools rely on; a bad scene gets one message naming the key and exit status 2.
#include <gtest/gtest.h>

#include <array>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <iterator>
#include <memory>
#include <nlohmann/json.hpp>
#include <sstream>

#include <sys/wait.h>
#include <cmath>
#include <cstdint>
#include <string>

namespace {

struct Result {
  int status;
  std::string out;
};

enum class Stream { Both, Out, Err };

// `shell` goes before the command (e.g. a ulimit for it).
Result run(const std::string& args, Stream stream = Stream::Both, const std::string& shell = "") {
  const char* redirect = stream == Stream::Both ? " 2>&1" : stream == Stream::Out ? " 2>/dev/null" : " 2>&1 >/dev/null";
  const std::string cmd = shell + std::string(SIMULATE_EXE) + " " + args + redirect;
  std::unique_ptr<FILE, int (*)(FILE*)> pipe(popen(cmd.c_str(), "r"), pclose);
  std::string out;
  std::array<char, 4096> buf;
  while (fgets(buf.data(), buf.size(), pipe.get())) out += buf.data();
  const int raw = pclose(pipe.release());
  return {WEXITSTATUS(raw), out};
}

std::string write_scene(const std::string& name, const std::string& text) {
  const std::string path = ::testing::TempDir() + name;
  std::ofstream(path) << text;
  return path;
}

}  // namespace

TEST(SimulateCli, PlateSceneJsonHasTheContractKeys) {
  const Result r = run("config/scenes/vibrated_1d_fig3.yaml --duration 2000 --seed 3 --json");
  ASSERT_EQ(r.status, 0) << r.out;
  const auto j = nlohmann::json::parse(r.out);
  for (const char* key : {"dimension", "N", "sim_time", "wall_seconds", "events", "events_per_wall_second", "E_K",
                          "Z_mean", "Z_var", "K_CM", "collapsed", "energy_residual", "zeta", "theta", "P_b",
                          "engine_cpu_share", "engine_preemptions_per_second", "engine_waits_per_second"})
    EXPECT_TRUE(j.contains(key)) << key;
  EXPECT_EQ(j["N"], 100);
  EXPECT_EQ(j["seed"], 3);
  EXPECT_NEAR(j["sim_time"].get<double>(), 2000.0, 1e-6);
  // The engine thread's share of the wall time: measured (0 only where the platform has no
  // per-thread usage), never more than the wall allows.
  const double share = j["engine_cpu_share"].get<double>();
#if defined(__linux__)
  EXPECT_GT(share, 0.0);
#endif
  const double wall = j["wall_seconds"].get<double>();
  // Within 10 ms of the wall: the run takes ~30 ms, and a thread's rusage came out up to ~2 ms
  // above its wall time here (the kernel's tick-based split into user and system time).
  EXPECT_LE(share * wall, wall + 0.01);
}

TEST(SimulateCli, ThermalSceneLeavesOutPlateFields) {
  const Result r = run("config/scenes/thermal_1d_equilibrium.yaml --duration 1000 --json");
  ASSERT_EQ(r.status, 0) << r.out;
  const auto j = nlohmann::json::parse(r.out);
  for (const char* key :
       {"zeta", "theta", "P_b", "Gamma", "omega_hat", "drive_omega_hat", "E_K_x", "events_per_free_time"})
    EXPECT_FALSE(j.contains(key)) << key;
  EXPECT_TRUE(j.contains("E_K"));
}

// The shipped periodic box: its pressure and collision rate against the hard-sphere fluid's, and
// nothing of a bed (no centre of mass, wall or plate keys); the stream options it has no use
// for are refused by name, exit 2.
TEST(SimulateCli, PeriodicBoxReportsTheFluidsPressureAndNothingOfABed) {
  const Result r = run("config/scenes/box_3d.yaml --duration 40 --json", Stream::Out);
  ASSERT_EQ(r.status, 0) << r.out;
  const auto j = nlohmann::json::parse(r.out);
  EXPECT_EQ(j["boundary"], "periodic_box");
  EXPECT_NEAR(j["packing_fraction"].get<double>(), 0.3, 1e-12);
  EXPECT_NEAR(j["L_hat_z"].get<double>(), 19.11, 0.01);
  const double Z = j["compressibility"], Z_err = j["compressibility_err"], kolafa = j["compressibility_kolafa"];
  EXPECT_NEAR(Z, kolafa, 5.0 * Z_err + 0.001 * kolafa);
  EXPECT_NEAR(j["collision_rate"].get<double>() / j["collision_rate_enskog"].get<double>(), 1.0,
              5.0 * j["collision_rate_err"].get<double>() / j["collision_rate_enskog"].get<double>() + 0.001);
  EXPECT_NEAR(j["kT"].get<double>(), 1.0, 0.05);
  EXPECT_LT(std::abs(j["energy_residual"].get<double>()), 1e-10);
  for (const char* key : {"Z_mean", "K_CM", "wall_force", "virial_residual", "zeta", "Lambda", "steady", "c"})
    EXPECT_FALSE(j.contains(key)) << key;
  for (const char* option : {"--bag box.bag", "--profile 0.5", "--replicas 2"}) {
    const Result refused = run(std::string("config/scenes/box_3d.yaml --duration 1 ") + option, Stream::Err);
    EXPECT_EQ(refused.status, 2) << option;
    EXPECT_NE(refused.out.find(std::string(option).substr(0, std::string(option).find(' '))), std::string::npos)
        << refused.out;
    EXPECT_NE(refused.out.find("periodic_box"), std::string::npos) << refused.out;
  }
}

TEST(SimulateCli, ThermalWall2DSceneReportsComponentsAndLambdaButNoPlate) {
  const Result r = run("config/scenes/thermal_2d_fig6.yaml --duration 200 --json");
  ASSERT_EQ(r.status, 0) << r.out;
  const auto j = nlohmann::json::parse(r.out);
  for (const char* key :
       {"E_K", "E_K_x", "E_K_z", "lambda", "min_separation", "L_hat", "Lambda", "events_per_free_time"})
    EXPECT_TRUE(j.contains(key)) << key;
  // A dilute fluid: far below the jammed 1e3 (docs/cli.md).
  EXPECT_GT(j["events_per_free_time"].get<double>(), 0.0);
  EXPECT_LT(j["events_per_free_time"].get<double>(), 1.0);
  for (const char* key : {"zeta", "theta", "P_b", "Gamma", "omega_hat", "drive_omega_hat"})
    EXPECT_FALSE(j.contains(key)) << key;
  EXPECT_EQ(j["dimension"], 2);
  // lambda = (sqrt(pi)/2) (N/L_hat) sqrt(1 - r^2) with N = 200, L_hat = 10, r = 0.999.
  EXPECT_NEAR(j["lambda"].get<double>(), 0.5 * std::sqrt(M_PI) * 20.0 * std::sqrt(1 - 0.999 * 0.999), 1e-12);
  EXPECT_NEAR(j["E_K_x"].get<double>() + j["E_K_z"].get<double>(), j["E_K"].get<double>(),
              1e-9 * j["E_K"].get<double>());
}

TEST(SimulateCli, Vibrated2DSceneHasPlateFieldsButNoLambda) {
  const Result r = run("config/scenes/vibrated_2d.yaml --duration 500 --json");
  ASSERT_EQ(r.status, 0) << r.out;
  const auto j = nlohmann::json::parse(r.out);
  for (const char* key : {"zeta", "P_b", "E_K_x", "E_K_z"}) EXPECT_TRUE(j.contains(key)) << key;
  EXPECT_FALSE(j.contains("lambda"));
}

TEST(SimulateCli, ARunStoppedEarlySaysWhereAndWhatItHas) {
  // The Fig. 3 column makes ~312000 events in its 2e4 of warm-up and ~16 per time unit after;
  // max_events stops it about half-way through 32 blocks of 62.5, or inside the first of 32
  // blocks of 3.1e7. stdout stays one JSON object; the note goes to stderr.
  const std::string fig3 =
      "dimension: 1\nN: 100\nrestitution: 0.99\nwarmup: 2.0e4\nseed: 1\n"
      "boundary: {type: vibrating_plate, Gamma: 160, omega: 1.0}\nmax_events: ";
  const std::string midway = write_scene("midway.yaml", fig3 + "328000\nduration: 2000\n");
  const auto j = nlohmann::json::parse(run(midway + " --json", Stream::Out).out);
  EXPECT_EQ(j["stop_reason"], "max_events");
  const int blocks = j["blocks"].get<int>();
  EXPECT_GE(blocks, 2);
  EXPECT_LT(blocks, 32);
  EXPECT_TRUE(j["E_K_err"].is_number());
  const Result note = run(midway + " --json", Stream::Err);
  EXPECT_EQ(note.status, 0) << note.out;
  EXPECT_NE(note.out.find("stopped early (max_events)"), std::string::npos) << note.out;
  EXPECT_NE(note.out.find(std::to_string(blocks) + " of 32 averaging blocks of 62.5 complete"), std::string::npos)
      << note.out;
  EXPECT_NE(note.out.find("over those " + std::to_string(blocks) + " blocks"), std::string::npos) << note.out;

  const std::string early = write_scene("early.yaml", fig3 + "400000\nduration: 1.0e9\n");
  const auto k = nlohmann::json::parse(run(early + " --json", Stream::Out).out);
  EXPECT_EQ(k["blocks"], 0);
  EXPECT_TRUE(k["E_K"].is_null());
  const Result none = run(early + " --json", Stream::Err);
  EXPECT_NE(none.out.find("0 of 32 averaging blocks"), std::string::npos) << none.out;
  EXPECT_NE(none.out.find("no average was taken"), std::string::npos) << none.out;

  // So does a stream written to a bag: how many of its samples it made (all in the bag).
  const std::string bag = ::testing::TempDir() + "early.bag";
  const auto b = nlohmann::json::parse(run(midway + " --bag " + bag + " --overwrite --json", Stream::Out).out);
  EXPECT_EQ(b["stop_reason"], "max_events");
  const std::uint64_t samples = b["samples"].get<std::uint64_t>();
  // floor(2000 / (2 pi / 8)) + 1 = 2547 samples in the whole duration.
  EXPECT_GT(samples, 0u);
  EXPECT_LT(samples, 2547u);
  // A collapse says what it is and what keeps such runs going.
  const std::string collapsing = write_scene("collapsing.yaml",
                                             "dimension: 1\nN: 100\nrestitution: 0.8\nduration: 1.0e4\n"
                                             "boundary: {type: vibrating_plate, Gamma: 160, omega: 1.0}\n");
  const Result collapse = run(collapsing + " --json", Stream::Err);
  EXPECT_NE(collapse.out.find("stopped early (collapsed)"), std::string::npos) << collapse.out;
  EXPECT_NE(collapse.out.find("inelastic collapse"), std::string::npos) << collapse.out;
  EXPECT_NE(collapse.out.find("scene key tc"), std::string::npos) << collapse.out;

  const Result streamed = run(midway + " --bag " + bag + " --overwrite --json", Stream::Err);
  EXPECT_NE(streamed.out.find("stopped early (max_events)"), std::string::npos) << streamed.out;
  EXPECT_NE(streamed.out.find(std::to_string(samples) + " of 2547 samples were produced"), std::string::npos)
      << streamed.out;

  // A run that reaches its end says nothing.
  EXPECT_EQ(run("config/scenes/vibrated_1d_fig3.yaml --duration 200 --json", Stream::Err).out, "");
  EXPECT_EQ(
      run("config/scenes/vibrated_1d_fig3.yaml --duration 200 --bag " + bag + " --overwrite --json", Stream::Err).out,
      "");
}

TEST(SimulateCli, BadValuesExitTwoNamingTheKey) {
  const std::string base = "dimension: 1\nduration: 10\nboundary: {type: floor}\n";
  for (auto [text, key] :
       {std::pair{base + "N: 0\nrestitution: 1\n", "'N'"},
        {base + "N: 5\nrestitution: 1.5\n", "'restitution'"},
        {base + "N: 5\nrestitution: .nan\n", "'restitution'"},
        {base + "N: 5\nrestitution: 1\nspeed: 3\n", "'speed'"},
        {base + "N: 5\nrestitution: 1\nL_hat: 10\n", "'L_hat'"},
        {"dimension: 2\nN: 5\nrestitution: 1\nduration: 10\nboundary: {type: floor}\n", "'width'"},
        {"dimension: 2\nN: 5\nrestitution: 1\nduration: 10\nL_hat: 0.5\nboundary: {type: floor}\n", "'L_hat'"},
        {"dimension: 4\nN: 5\nrestitution: 1\nduration: 10\nboundary: {type: floor}\n", "'dimension'"},
        {"dimension: 3\nN: 5\nrestitution: 1\nduration: 10\nboundary: {type: floor}\n", "'width'"},
        {"dimension: 3\nN: 5\nrestitution: 1\nduration: 10\nL_hat: 2\nboundary: {type: floor}\n", "'L_hat'"},
        {"dimension: 2\nN: 5\nrestitution: 1\nduration: 10\nL_hat: 10\nboundary: {type: vibrating_plate, Gamma: 10, "
         "omega: 1, restitution: 0.5}\n",
         "'boundary.restitution'"}}) {
    const Result r = run(write_scene("bad.yaml", text) + " --json");
    EXPECT_EQ(r.status, 2) << r.out;
    EXPECT_NE(r.out.find(key), std::string::npos) << r.out;
  }
  EXPECT_EQ(run("/nonexistent.yaml").status, 2);
}

TEST(SimulateCli, BadArgumentsExitTwoNamingTheOptionAndItsRange) {
  const std::string scene = "config/scenes/vibrated_1d_fig3.yaml ";
  for (const auto& [args, words] : std::vector<std::pair<std::string, std::string>>{
           {"--duration -1", "--duration: must be a finite number > 0, got -1"},
           {"--duration nan", "--duration: 'nan' is not a decimal number"},
           {"--duration 0x10", "--duration: '0x10' is not a decimal number"},  // strtod: 16
           {"--profile 0", "--profile: must be a finite number > 0, got 0"},
           {"--profile abc", "--profile: 'abc' is not a decimal number"},
           {"--seed -3", "--seed: must be an integer in [0, 9007199254740992], got -3"},
           // A seed the scene format cannot hold (a bag of it would not load back), or past 2^64.
           {"--seed 9223372036854775807", "--seed: must be an integer in [0, 9007199254740992]"},
           {"--seed 18446744073709551615", "--seed: must be an integer in [0, 9007199254740992]"},
           {"--samples-per-message 1.5", "--samples-per-message: must be an integer in [1, 1000000], got 1.5"},
           {"--bag ''", "--bag: needs a file path, got ''"},
           {"--bag config/scenes/vibrated_1d_fig3.yaml", "is the scene file itself"},
           {"--duration 1e10 --bag /tmp/never.bag", "'warmup' + 'duration' = 1e+10 is past what ROS time stamps hold"},
           {"--profile 1 --bag /tmp/x.bag", "excludes"},
           {"--bag /nonexistent/x.bag",
            "--bag /nonexistent/x.bag: its directory /nonexistent is missing or not writable"},
           {"--bag /dev/full", "--bag /dev/full: exists and is not a regular file"}}) {
    const Result r = run(scene + args);
    EXPECT_EQ(r.status, 2) << args << ": " << r.out;
    EXPECT_NE(r.out.find(words), std::string::npos) << args << ": " << r.out;
  }
  EXPECT_EQ(run("--help").status, 0);
}

TEST(SimulateCli, AnExistingFileIsNeverClobberedByARunThatDoesNotStart) {
  const std::string bag = ::testing::TempDir() + "precious.bag";
  std::remove(bag.c_str());
  ASSERT_EQ(run("config/scenes/vibrated_1d_fig3.yaml --duration 200 --bag " + bag).status, 0);
  const auto bytes = [&] {
    std::ifstream in(bag, std::ios::binary);
    return std::string(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
  };
  const std::string before = bytes();
  ASSERT_GT(before.size(), 4096u);
  const Result again = run("config/scenes/vibrated_1d_fig3.yaml --duration 200 --bag " + bag);
  EXPECT_EQ(again.status, 2) << again.out;
  EXPECT_NE(again.out.find(bag + ": exists; not overwritten (--overwrite replaces it)"), std::string::npos)
      << again.out;
  // A run refused for memory, with --overwrite, used to truncate the bag to a 4 KB stub first:
  // every check that can refuse it comes before the file is touched.
  const std::string huge = write_scene("huge.yaml",
                                       "dimension: 2\nN: 100000000\nL_hat: 1000\nrestitution: 0.9\n"
                                       "duration: 10\nboundary: {type: thermal_wall, Lambda: 10}\n");
  const Result refused = run(huge + " --bag " + bag + " --overwrite", Stream::Both, "ulimit -v 2000000; ");
  EXPECT_EQ(refused.status, 2) << refused.out;
  EXPECT_NE(refused.out.find("'N' = 100000000"), std::string::npos) << refused.out;
  EXPECT_EQ(bytes(), before);
}

TEST(SimulateCli, AveragesOfATransientAreFlaggedAsNotSteady) {
  // 1000 disks start on a lattice spread over twice the scale height: after 2 time units of
  // warm-up the gas is still falling onto the wall, and over the next 10 the mean wall force is
  // 0.49 +- 0.05 M g.
  const std::string falling =
      write_scene("falling.yaml",
                  "dimension: 2\nN: 1000\nL_hat: 10\nrestitution: 0.99\nduration: 10\nwarmup: 2\n"
                  "boundary: {type: thermal_wall, Lambda: 1000}\n");
  const auto j = nlohmann::json::parse(run(falling + " --json", Stream::Out).out);
  EXPECT_EQ(j["wall_force_balanced"], false);
  EXPECT_LT(j["wall_force"].get<double>(), 0.9 * 1000.0);
  const Result note = run(falling + " --json", Stream::Err);
  // The energy balance tells it (the E_K drift over 0.2 c/g cannot be told from a fluctuation).
  EXPECT_NE(note.out.find("not a steady state: the energy input is"), std::string::npos) << note.out;
  EXPECT_NE(note.out.find("the mean wall force is 0.4"), std::string::npos) << note.out;
  EXPECT_EQ(j["steady"], false);
  // The shipped Fig. 3 scene balances, and says nothing.
  const Result fig3 = run("config/scenes/vibrated_1d_fig3.yaml --duration 2000 --json", Stream::Both);
  EXPECT_EQ(nlohmann::json::parse(fig3.out)["wall_force_balanced"], true) << fig3.out;
  EXPECT_EQ(nlohmann::json::parse(fig3.out)["steady"], true) << fig3.out;
}

TEST(SimulateCli, ASceneInOtherUnitsGivesTheSameDimensionlessSummary) {
  // The same physical scene in m = d = g = 1 and in SI-like units (d = 1 cm, m = 5 mg, g = 9.81):
  // the same seed draws the same dimensionless start and wall speeds, so over a few collisions
  // per particle every dimensionless key agrees (2D: E_K to 1e-14 after 3 time units, 1e-11
  // after 5, 3e-6 after 12, O(1) by 20: the round-off of the scaling grows chaotically). Lengths
  // in the JSON are in d, energies in m g d, times in sqrt(d / g).
  const double d = 0.01, m = 5e-6, g = 9.81, tau = std::sqrt(d / g), mgd = m * g * d;
  const auto both = [&](const std::string& unit, const std::string& scaled) {
    const auto a = nlohmann::json::parse(run(write_scene("unit.yaml", unit) + " --json", Stream::Out).out);
    const auto b = nlohmann::json::parse(run(write_scene("scaled.yaml", scaled) + " --json", Stream::Out).out);
    return std::make_pair(a, b);
  };
  const auto close = [](double x, double y, double tol) { return std::abs(x - y) <= tol * std::max(1.0, std::abs(x)); };
  const auto exact = [](double x) {
    std::ostringstream os;
    os << std::setprecision(17) << x;
    return os.str();
  };
  const std::string T = exact(50.0 * mgd), dur = exact(5.0 * tau);
  const auto [a, b] = both(
      "dimension: 2\nN: 20\nL_hat: 10\nrestitution: 0.95\nduration: 5\nblocks: 4\n"
      "boundary: {type: thermal_wall, Lambda: 50}\n",
      "dimension: 2\nN: 20\nwidth: 0.1\ndiameter: 0.01\nmass: 5.0e-6\ngravity: 9.81\nrestitution: 0.95\n"
      "duration: " +
          dur + "\nblocks: 4\nboundary: {type: thermal_wall, temperature: " + T + "}\n");
  ASSERT_EQ(a["events"], b["events"]);
  EXPECT_TRUE(close(a["Z_mean"].get<double>(), b["Z_mean"].get<double>() / d, 1e-9))
      << a["Z_mean"] << " " << b["Z_mean"];
  EXPECT_TRUE(close(a["E_K"].get<double>(), b["E_K"].get<double>() / mgd, 1e-9)) << a["E_K"] << " " << b["E_K"];
  EXPECT_TRUE(close(a["wall_force"].get<double>(), b["wall_force"].get<double>() / (m * g), 1e-9));
  for (const char* key : {"min_separation", "max_height", "position_resolution", "Lambda", "lambda", "L_hat"})
    EXPECT_TRUE(close(a[key].get<double>(), b[key].get<double>(), 1e-9)) << key << ": " << a[key] << " vs " << b[key];

  // A 1D plate: Gamma and A0 / d the same, omega in units of sqrt(g / d).
  const std::string omega = exact(0.5 / tau);
  const auto [p, q] = both(
      "dimension: 1\nN: 10\nrestitution: 0.9\nduration: 40\nblocks: 4\n"
      "boundary: {type: vibrating_plate, Gamma: 40, omega: 0.5}\n",
      "dimension: 1\nN: 10\ndiameter: 0.01\nmass: 5.0e-6\ngravity: 9.81\nrestitution: 0.9\nduration: " +
          exact(40.0 * tau) + "\nblocks: 4\nboundary: {type: vibrating_plate, Gamma: 40, omega: " + omega + "}\n");
  ASSERT_EQ(p["events"], q["events"]);
  EXPECT_TRUE(close(p["Z_mean"].get<double>(), q["Z_mean"].get<double>() / d, 1e-9))
      << p["Z_mean"] << " " << q["Z_mean"];
  for (const char* key : {"min_separation", "max_height", "position_resolution", "zeta", "theta", "P_b_scaled",
                          "drive_omega_hat", "A0_omega_over_c"})
    EXPECT_TRUE(close(p[key].get<double>(), q[key].get<double>(), 1e-9)) << key << ": " << p[key] << " vs " << q[key];
}

TEST(SimulateCli, ReplicaBagsAreJudgedBeforeAnyIsWritten) {
  // One replica's bag refused (there already, a directory, no such folder): no bag at all, where
  // replica 0 used to write a full OUT_r0.bag before replica 1 was refused.
  const std::string out = ::testing::TempDir() + "judged.bag", r0 = ::testing::TempDir() + "judged_r0.bag",
                    r1 = ::testing::TempDir() + "judged_r1.bag";
  std::remove(r0.c_str());
  std::ofstream(r1) << "an earlier file";
  const std::string scene = "config/scenes/vibrated_1d_fig3.yaml --duration 1000 --replicas 2 --bag ";
  const Result there = run(scene + out, Stream::Err);
  EXPECT_EQ(there.status, 2) << there.out;
  EXPECT_NE(there.out.find("judged_r1.bag: exists; not overwritten"), std::string::npos) << there.out;
  EXPECT_FALSE(std::filesystem::exists(r0));
  const Result dir = run(scene + ::testing::TempDir(), Stream::Err);
  EXPECT_EQ(dir.status, 2) << dir.out;
  EXPECT_NE(dir.out.find("is a directory"), std::string::npos) << dir.out;
  const Result missing = run(scene + "/nonexistent/x.bag", Stream::Err);
  EXPECT_EQ(missing.status, 2) << missing.out;
  EXPECT_NE(missing.out.find("missing or not writable"), std::string::npos) << missing.out;
  std::remove(r1.c_str());
}

TEST(SimulateCli, AFileSizeLimitIsAFullDiskNotAKill) {
  // ulimit -f: writes fail with EFBIG as on a full disk (SIGXFSZ is ignored), so the run ends
  // with exit 1, the summary printed and the bag readable after reindex, not killed by the signal.
  const std::string bag = ::testing::TempDir() + "limited.bag";
  const Result r = run("config/scenes/vibrated_1d_fig3.yaml --duration 2e5 --overwrite --json --bag " + bag,
                       Stream::Out, "ulimit -f 200; ");
  EXPECT_EQ(r.status, 1) << r.out;
  const auto j = nlohmann::json::parse(r.out);
  EXPECT_EQ(j["bag_complete"], false);
  EXPECT_NE(j["bag_error"].get<std::string>().find("Error writing"), std::string::npos) << r.out;
}

// Replicas that run at once share the memory: an N that one engine may have is refused for two
// at once, naming them, before any engine allocates (it used to end in std::bad_alloc).
namespace {
// The largest N a refusal names ("allowed range here [1, N]"), or -1 (a failure said why).
long named_maximum(const Result& refused) {
  EXPECT_EQ(refused.status, 2) << refused.out;
  const std::size_t at = refused.out.find("allowed range here [1, ");
  EXPECT_NE(at, std::string::npos) << refused.out;
  return at == std::string::npos ? -1 : std::stol(refused.out.substr(at + 23));
}
}  // namespace

TEST(SimulateCli, ReplicasRunningAtOnceMustFitTogether) {
  const auto scene_with = [](long N) {
    return write_scene("replicas_memory.yaml", "dimension: 2\nN: " + std::to_string(N) +
                                                   "\nL_hat: 1000\nrestitution: 0.9\nduration: 1\n"
                                                   "boundary: {type: thermal_wall, Lambda: 10}\n");
  };
  const std::string limit = "ulimit -v 2000000; ";
  const long most = named_maximum(run(scene_with(100000000), Stream::Both, limit));  // one engine's here
  ASSERT_GT(most, 1000);
  const Result two = run(scene_with(most * 3 / 4) + " --replicas 2 --threads 2", Stream::Both, limit);
  EXPECT_EQ(two.status, 2) << two.out;
  EXPECT_NE(two.out.find("for each of the 2 replicas that run at once"), std::string::npos) << two.out;
}

// The memory check's named maximum runs: under a 1 GB address limit, the N it allows (1D rods,
// 2D disks and 3D spheres) builds its engine and streams, where an estimate 25 % low died of std::bad_alloc.
TEST(SimulateCli, TheNamedMaximumRunsUnderAnAddressLimit) {
  for (const char* kind : {"dimension: 1\n", "dimension: 2\nL_hat: 1000\n", "dimension: 3\nL_hat: 1000\n"}) {
    const auto scene_with = [kind](long N) {
      return write_scene("named_maximum.yaml", std::string(kind) + "N: " + std::to_string(N) +
                                                   "\nrestitution: 0.9\nduration: 1\nwarmup: 0\nmax_events: 1000\n"
                                                   "boundary: {type: thermal_wall, Lambda: 10}\n");
    };
    const std::string limit = "ulimit -v 1000000; ";
    const long most = named_maximum(run(scene_with(90000000), Stream::Both, limit));
    ASSERT_GT(most, 1000);
    const Result ran = run(scene_with(most), Stream::Both, limit);
    EXPECT_EQ(ran.status, 0) << kind << "N = " << most << ": " << ran.out.substr(0, 300);
  }
}
