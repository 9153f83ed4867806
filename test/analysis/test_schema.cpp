// The declared result schemas (record_analysis.hpp, run.hpp) against what a user reads: the
// .msg files, the key table in docs/cli.md and the JSON the writers make.
#include <gtest/gtest.h>

#include <fstream>
#include <iterator>
#include <map>
#include <regex>
#include <set>
#include <sstream>
#include <string>

#include "granular_langevin/analysis/record_analysis.hpp"
#include "granular_langevin/core/measure/hard_sphere_box.hpp"

namespace ga = granular_langevin::analysis;
namespace gc = granular_langevin::core;

namespace {
std::string read_text(const std::string& path) {
  std::ifstream in(path);
  EXPECT_TRUE(in.good()) << path;
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

// The float64 fields of a message definition, in order.
std::set<std::string> float_fields(const std::string& msg) {
  std::set<std::string> out;
  std::istringstream in(read_text("msg/" + msg + ".msg"));
  const std::regex field(R"(^\s*float64\s+(\w+))");
  for (std::string line; std::getline(in, line);)
    if (std::smatch m; std::regex_search(line, m, field)) out.insert(m[1]);
  return out;
}

template <class Key, std::size_t N>
void add_names(std::set<std::string>& names, const Key (&keys)[N], bool estimates) {
  for (const Key& k : keys) {
    names.insert(k.key.name);
    if (estimates) names.insert(std::string(k.key.name) + "_err");
  }
}
}  // namespace

TEST(Schema, PlateAndThermalMessagesCarryExactlyTheirKeys) {
  std::set<std::string> plate, thermal;
  add_names(plate, ga::kPlateEstimates, true);
  add_names(plate, ga::kPlateValues, false);
  add_names(thermal, ga::kThermalEstimates, true);
  add_names(thermal, ga::kThermalValues, false);
  EXPECT_EQ(float_fields("PlateFit"), plate);
  EXPECT_EQ(float_fields("ThermalFit"), thermal);
}

TEST(Schema, LangevinFitCarriesEveryBandEstimateAndOnlyDeclaredOnes) {
  const std::set<std::string> fields = float_fields("LangevinFit");
  std::set<std::string> band, declared;
  add_names(band, ga::kBandEstimates, true);
  for (const std::string& name : band) EXPECT_TRUE(fields.count(name)) << "LangevinFit lacks " << name;
  add_names(declared, ga::kBandEstimates, true);
  add_names(declared, ga::kRecordEstimates, true);
  // Every field with an error bar is a declared estimate (the rest are the band, scales and gof).
  for (const std::string& f : fields)
    if (fields.count(f + "_err")) {
      EXPECT_TRUE(declared.count(f)) << "LangevinFit." << f << " is in no schema";
    }
}

TEST(Schema, KeyTableInDocsIsTheDeclaredOne) {
  const std::string doc = read_text("docs/cli.md");
  const std::string begin =
      "<!-- key table: generated from the schema, test Schema.KeyTableInDocsIsTheDeclaredOne -->\n";
  const std::string end = "<!-- end of key table -->";
  const std::size_t a = doc.find(begin), b = doc.find(end);
  ASSERT_NE(a, std::string::npos) << "docs/cli.md lacks the marker " << begin;
  ASSERT_NE(b, std::string::npos);
  EXPECT_EQ(doc.substr(a + begin.size(), b - a - begin.size()), ga::key_table())
      << "docs/cli.md's key table should read:\n"
      << ga::key_table();
}

// A name two results report (simulate --json's and analyze_bag's E_K, zeta, ...) is one
// declared key, so the two cannot mean different things.
TEST(Schema, EachNameIsOneKeyAcrossEveryResult) {
  std::map<std::string, const gc::Key*> seen;
  int shared = 0;
  const auto check = [&](const auto& table) {
    for (const auto& entry : table) {
      const auto [it, fresh] = seen.emplace(entry.key.name, &entry.key);
      if (!fresh) {
        ++shared;
        EXPECT_EQ(it->second, &entry.key) << entry.key.name << " is declared twice";
      }
    }
  };
  check(gc::kRunEstimates), check(gc::kRunValues), check(gc::kRunPlateEstimates), check(gc::kRunPlateValues);
  check(gc::kBoxEstimates), check(gc::kBoxValues);
  check(ga::kRecordEstimates), check(ga::kRecordValues), check(ga::kBandEstimates), check(ga::kPlateEstimates);
  check(ga::kPlateValues), check(ga::kThermalEstimates), check(ga::kThermalValues);
  EXPECT_GE(shared, 14);  // the moments, the plate's response and power, the drive, c
}

TEST(Schema, JsonHasEachKeyOfItsSceneAndNoOther) {
  ga::RecordAnalysis a;
  a.dimension = 2;
  a.plate = ga::PlateAnalysis{};
  a.fits.resize(1);
  const nlohmann::json j = ga::to_json(a);
  for (const auto& k : ga::kRecordEstimates)
    EXPECT_EQ(j.contains(std::string(k.key.name) + "_err"), gc::reported_in(k.key.scenes, 2)) << k.key.name;
  for (const auto& k : ga::kPlateEstimates) EXPECT_TRUE(j.contains(std::string(k.key.name) + "_err")) << k.key.name;
  for (const auto& k : ga::kPlateValues) EXPECT_TRUE(j.contains(k.key.name)) << k.key.name;
  for (const auto& k : ga::kBandEstimates) {
    EXPECT_TRUE(j["fits"][0].contains(std::string(k.key.name) + "_err")) << k.key.name;
    EXPECT_TRUE(j.contains(k.key.name)) << "the first band's " << k.key.name << " at the top level";
  }
  for (const auto& k : ga::kThermalValues) EXPECT_FALSE(j.contains(k.key.name)) << "a plate record with " << k.key.name;
  EXPECT_FALSE(j.contains("E_K_xy"));
  a.dimension = 3;
  EXPECT_TRUE(ga::to_json(a).contains("E_K_xy"));
  EXPECT_FALSE(ga::to_json(a).contains("E_K_x"));
}
