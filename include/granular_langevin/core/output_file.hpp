// Files the tools and nodes write: result files they rewrite while they run (summaries), which a
// reader, or a kill mid-write, must see whole (the previous version or the new one); and new
// files (bags), which never replace an existing file by accident nor follow a planted link.
#pragma once

#include <string>

namespace granular_langevin::core {

// Writes `text` to a new temporary file beside `path` (O_EXCL, random name), syncs it, then
// renames it over `path` (atomic on one file system). Throws std::runtime_error naming the path
// if a step fails, or if `path` holds a ROS bag (a summary never replaces a recording).
void write_file_atomically(const std::string& path, const std::string& text);

// Whether a file can be created at `path`: it is not a directory, and its directory exists and
// is writable. Checked when a node starts, so that a bad path is a parameter error, not a result
// lost at the end.
bool can_create_file(const std::string& path);

// Creates `path` as a new, empty regular file (O_EXCL | O_NOFOLLOW). An existing file is
// refused unless `overwrite` (the message names `overwrite_option`, the way to ask for it),
// then removed first; a symbolic link or a non-regular file is always refused. Throws
// std::invalid_argument naming the path and the cause.
void create_new_file(const std::string& path, bool overwrite, const std::string& overwrite_option);

// Whether `a` and `b` name one file (after resolving ".", "..", and links that exist).
bool same_file_path(const std::string& a, const std::string& b);

// Whether `path` starts with the ROS bag magic "#ROSBAG ".
bool is_bag_file(const std::string& path);

}  // namespace granular_langevin::core
