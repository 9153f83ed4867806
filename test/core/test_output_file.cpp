// Result files rewritten while they are read: every read sees one whole version (a plain
// truncate-and-write shows readers empty and half-written files); a path whose directory is
// missing is refused up front, and a failed write says which path and leaves no temporary file.
#include <gtest/gtest.h>
#include <sys/stat.h>
#include <sys/sysmacros.h>
#include <unistd.h>

#include <atomic>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>
#include <thread>
#include <vector>

#include "granular_langevin/core/platform/output_file.hpp"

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

TEST(OutputFile, SpecialFilesAreNeverReplacedNorOpened) {
  // Made privately in the test's own folder, never a system path: a FIFO (opening it to read
  // would block until a writer comes), a character device like /dev/null (as root) and a
  // directory.
  const std::string fifo = ::testing::TempDir() + "summary.fifo", device = ::testing::TempDir() + "summary.dev";
  std::remove(fifo.c_str()), std::remove(device.c_str());
  ASSERT_EQ(::mkfifo(fifo.c_str(), 0600), 0);
  std::vector<std::string> special = {fifo, ::testing::TempDir() + "."};
  const bool have_device = ::mknod(device.c_str(), S_IFCHR | 0600, makedev(1, 3)) == 0;
  if (have_device) special.push_back(device);
  for (const std::string& path : special) {
    EXPECT_TRUE(core::exists_not_regular(path)) << path;
    EXPECT_FALSE(core::can_create_file(path)) << path;
    EXPECT_FALSE(core::is_bag_file(path)) << path;  // returns at once, a FIFO included
  }
  try {
    core::write_file_atomically(fifo, "{}");
    FAIL() << "a FIFO was replaced";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("not a regular file"), std::string::npos) << e.what();
  }
  struct stat st {};
  ASSERT_EQ(::stat(fifo.c_str(), &st), 0);
  EXPECT_TRUE(S_ISFIFO(st.st_mode));  // still the FIFO
  if (have_device) {
    EXPECT_THROW(core::write_file_atomically(device, "{}"), std::runtime_error);
    ASSERT_EQ(::stat(device.c_str(), &st), 0);
    EXPECT_TRUE(S_ISCHR(st.st_mode));  // still the device
  }
  std::remove(fifo.c_str()), std::remove(device.c_str());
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

TEST(OutputFile, NewFilesNeverReplaceOrFollowWhatIsThere) {
  const std::string dir = ::testing::TempDir() + "new_files/";
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  const std::string victim = dir + "victim.txt", bag = dir + "run.bag";
  { std::ofstream(victim) << "keep me"; }
  // An existing file is refused, and named with the way to replace it.
  { std::ofstream(bag) << "an earlier recording"; }
  try {
    core::create_new_file(bag, false, "--overwrite");
    FAIL() << "an existing file was replaced";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find(bag + ": exists; not overwritten (--overwrite replaces it)"),
              std::string::npos)
        << e.what();
  }
  EXPECT_EQ(read_all(bag), "an earlier recording");
  core::create_new_file(bag, true, "--overwrite");  // asked for: replaced by an empty file
  EXPECT_EQ(read_all(bag), "");
  // A planted link is never followed, even when overwriting is allowed.
  const std::string link = dir + "link.bag";
  std::filesystem::create_symlink(victim, link);
  for (const bool overwrite : {false, true}) {
    EXPECT_THROW(core::create_new_file(link, overwrite, "--overwrite"), std::invalid_argument);
    EXPECT_EQ(read_all(victim), "keep me");
  }
  EXPECT_THROW(core::create_new_file("/dev/null", true, "--overwrite"), std::invalid_argument);
  // A summary never replaces a bag, and its temporary never follows a link planted at the
  // name it used to take (<path>.tmp<pid>).
  { std::ofstream(bag) << "#ROSBAG V2.0\n..."; }
  EXPECT_THROW(core::write_file_atomically(bag, "{}"), std::runtime_error);
  EXPECT_EQ(read_all(bag), "#ROSBAG V2.0\n...");
  const std::string summary = dir + "summary.json";
  std::filesystem::create_symlink(victim, summary + ".tmp" + std::to_string(::getpid()));
  core::write_file_atomically(summary, "{}");
  EXPECT_EQ(read_all(summary), "{}");
  EXPECT_EQ(read_all(victim), "keep me");
  // Two names of one file are one output.
  EXPECT_TRUE(core::same_file_path(dir + "a.json", dir + "./a.json"));
  EXPECT_TRUE(core::same_file_path(link, victim));
  EXPECT_FALSE(core::same_file_path(dir + "a.json", dir + "b.json"));
  EXPECT_FALSE(core::same_file_path("", ""));
}
