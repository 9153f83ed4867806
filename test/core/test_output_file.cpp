// Result files rewritten while they are read: every read sees one whole version (a plain
// truncate-and-write shows readers empty and half-written files); a path whose directory is
// missing is refused up front, and a failed write says which path and leaves no temporary file.
#include <gtest/gtest.h>

#include <atomic>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>
#include <thread>

#include "granular_langevin/core/output_file.hpp"

namespace core = granular_langevin::core;

namespace {
std::string read_all(const std::string& path) {
  std::ifstream in(path);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}
}  // namespace

TEST(OutputFile, ReadersSeeOnlyWholeVersions) {
  const std::string path = ::testing::TempDir() + "summary.json";
  const std::string a(1 << 20, 'a'), b(1 << 19, 'b');  // versions of different lengths
  core::write_file_atomically(path, a);
  std::atomic<bool> done{false};
  long reads = 0, torn = 0;
  std::thread reader([&] {
    while (!done.load()) {
      const std::string seen = read_all(path);
      ++reads;
      if (seen != a && seen != b) ++torn;
    }
  });
  for (int k = 0; k < 300; ++k) core::write_file_atomically(path, k % 2 ? a : b);
  done.store(true);
  reader.join();
  EXPECT_GT(reads, 10);
  EXPECT_EQ(torn, 0) << "of " << reads << " reads";
  EXPECT_EQ(read_all(path), a);  // the last version (k = 299)
  for (const auto& entry : std::filesystem::directory_iterator(::testing::TempDir()))
    EXPECT_EQ(entry.path().string().find("summary.json.tmp"), std::string::npos) << entry.path();
}

TEST(OutputFile, BadPathsAreRefusedAndNamed) {
  EXPECT_TRUE(core::can_create_file(::testing::TempDir() + "new.json"));
  EXPECT_TRUE(core::can_create_file("relative.json"));  // the working directory
  EXPECT_FALSE(core::can_create_file("/nonexistent/x.json"));
  EXPECT_FALSE(core::can_create_file(""));
  EXPECT_FALSE(core::can_create_file(::testing::TempDir()));  // a directory, not a file name
  const std::string dir = ::testing::TempDir() + "a_directory";
  std::filesystem::create_directories(dir);
  EXPECT_FALSE(core::can_create_file(dir));  // the same without the trailing slash
  try {
    core::write_file_atomically("/nonexistent/x.json", "{}");
    FAIL() << "no error";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("/nonexistent/x.json"), std::string::npos) << e.what();
  }
}
