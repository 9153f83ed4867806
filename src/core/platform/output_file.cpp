#include "granular_langevin/core/platform/output_file.hpp"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <stdexcept>
#include <system_error>

namespace granular_langevin::core {

namespace {
std::string directory_of(const std::string& path) {
  const std::size_t slash = path.find_last_of('/');
  if (slash == std::string::npos) return ".";
  return slash == 0 ? "/" : path.substr(0, slash);
}

std::string reason() { return std::strerror(errno); }

// Every byte of `text` to `fd`, then to the disk's cache: a full disk is an error here.
bool write_all(int fd, const std::string& text) {
  std::size_t done = 0;
  while (done < text.size()) {
    const ssize_t n = ::write(fd, text.data() + done, text.size() - done);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) return false;
    done += static_cast<std::size_t>(n);
  }
  return ::fsync(fd) == 0 || errno == EINVAL;  // EINVAL: a file that cannot be synced (a pipe)
}
}  // namespace

bool exists_not_regular(const std::string& path) {
  struct stat st {};
  if (::stat(path.c_str(), &st) != 0) return false;  // nothing there (a dangling link: nothing)
  return !S_ISREG(st.st_mode);
}

bool is_bag_file(const std::string& path) {
  // Only a regular file is looked into: opening a FIFO waits for a writer, a device may answer.
  struct stat st {};
  if (::lstat(path.c_str(), &st) != 0 || !S_ISREG(st.st_mode)) return false;
  const int fd = ::open(path.c_str(), O_RDONLY | O_NOFOLLOW | O_NONBLOCK | O_CLOEXEC);
  if (fd < 0) return false;
  char head[8] = {};
  const ssize_t n = ::read(fd, head, sizeof head);
  ::close(fd);
  return n == 8 && std::memcmp(head, "#ROSBAG ", 8) == 0;
}

void write_file_atomically(const std::string& path, const std::string& text) {
  // The temporary is made new (mkstemp: O_EXCL, a random name), so no planted file or link
  // beside the target is followed or overwritten; rename replaces a link, it does not follow it.
  if (is_bag_file(path)) throw std::runtime_error(path + ": is a ROS bag; a summary never replaces one");
  // A rename over a device or a FIFO would replace it (/dev/full became a JSON file).
  if (exists_not_regular(path))
    throw std::runtime_error(path +
                             ": exists and is not a regular file (a device, FIFO, socket or directory); "
                             "a summary is written only to a regular file or a new one");
  std::string tmp = path + ".tmpXXXXXX";
  const int fd = ::mkstemp(tmp.data());
  if (fd < 0) throw std::runtime_error(path + ": cannot create a temporary file beside it (" + reason() + ")");
  const bool written = write_all(fd, text);
  const std::string why = written ? std::string() : reason();
  ::fchmod(fd, 0644);
  ::close(fd);
  if (!written) {
    std::remove(tmp.c_str());
    throw std::runtime_error(path + ": cannot write " + tmp + " (" + why + ")");
  }
  if (std::rename(tmp.c_str(), path.c_str()) != 0) {
    const std::string rename_error = reason();
    std::remove(tmp.c_str());
    throw std::runtime_error(path + ": cannot replace it with " + tmp + " (" + rename_error + ")");
  }
}

bool can_create_file(const std::string& path) {
  if (path.empty() || path.back() == '/' || exists_not_regular(path)) return false;
  return ::access(directory_of(path).c_str(), W_OK | X_OK) == 0;
}

bool check_new_file(const std::string& path, bool overwrite, const std::string& overwrite_option) {
  if (path.empty() || path.back() == '/') throw std::invalid_argument(path + ": names a directory; name a file");
  struct stat st {};
  if (::lstat(path.c_str(), &st) != 0) {
    if (::access(directory_of(path).c_str(), W_OK | X_OK) != 0)
      throw std::invalid_argument(path + ": its directory " + directory_of(path) + " is missing or not writable");
    return false;
  }
  if (S_ISLNK(st.st_mode)) throw std::invalid_argument(path + ": is a symbolic link; name the file itself");
  if (!S_ISREG(st.st_mode)) throw std::invalid_argument(path + ": exists and is not a regular file");
  if (!overwrite)
    throw std::invalid_argument(path + ": exists; not overwritten (" + overwrite_option + " replaces it)");
  return true;
}

void create_new_file(const std::string& path, bool overwrite, const std::string& overwrite_option) {
  if (check_new_file(path, overwrite, overwrite_option) && ::unlink(path.c_str()) != 0)
    throw std::invalid_argument(path + ": cannot remove it (" + reason() + ")");
  const int fd = ::open(path.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_NOFOLLOW | O_CLOEXEC, 0644);
  if (fd < 0) throw std::invalid_argument(path + ": cannot create it (" + reason() + ")");
  ::close(fd);
}

bool same_file_path(const std::string& a, const std::string& b) {
  if (a.empty() || b.empty()) return false;
  std::error_code error_a, error_b;
  const auto ca = std::filesystem::weakly_canonical(a, error_a);
  const auto cb = std::filesystem::weakly_canonical(b, error_b);
  if (error_a || error_b) return a == b;
  return ca == cb;
}

}  // namespace granular_langevin::core
