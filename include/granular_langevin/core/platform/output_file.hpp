// Files the tools and nodes write: result files they rewrite while they run (summaries), which a
// reader, or a kill mid-write, must see whole (the previous version or the new one); and new
// files (bags), which never replace an existing file by accident nor follow a planted link.
#pragma once

#include <string>

namespace granular_langevin::core {

// Writes `text` to a new temporary file beside `path` (O_EXCL, random name), syncs it, then
// renames it over `path` (atomic on one file system). Throws std::runtime_error naming the path
// if a step fails, if `path` holds a ROS bag (a summary never replaces a recording), or if it is
// there and not a regular file.
void write_file_atomically(const std::string& path, const std::string& text);

// Whether a file can be created at `path`: nothing or a regular file is there (not a directory,
// device, FIFO or socket, which a rename would replace), and its directory exists and is writable. Checked when a node
// starts, so that a bad path is a parameter error, not a result lost at the end.
bool can_create_file(const std::string& path);

// Creates `path` as a new, empty regular file (O_EXCL | O_NOFOLLOW). An existing file is
// refused unless `overwrite` (the message names `overwrite_option`, the way to ask for it),
// then removed first; a symbolic link or a non-regular file is always refused. Throws
// std::invalid_argument naming the path and the cause.
void create_new_file(const std::string& path, bool overwrite, const std::string& overwrite_option);
// create_new_file's checks alone, nothing created or removed (for judging several outputs before
// writing any); true when a file is there to be replaced.
bool check_new_file(const std::string& path, bool overwrite, const std::string& overwrite_option);

// Whether `a` and `b` name one file (after resolving ".", "..", and links that exist).
bool same_file_path(const std::string& a, const std::string& b);

// Whether something that is not a regular file is at `path` (links followed).
bool exists_not_regular(const std::string& path);

// Whether `path` is a regular file starting with the ROS bag magic "#ROSBAG " (never opens
// anything else: a FIFO would block the open).
bool is_bag_file(const std::string& path);

}  // namespace granular_langevin::core
