// Result files the nodes rewrite while they run (summaries): a reader, or a kill mid-write, must
// see the previous version or the new one, never half of one.
#pragma once

#include <string>

namespace granular_langevin::core {

// Writes `text` to a temporary file beside `path`, then renames it over `path` (atomic on one
// file system). Throws std::runtime_error naming the path if either step fails.
void write_file_atomically(const std::string& path, const std::string& text);

// Whether a file can be created at `path`: it is not a directory, and its directory exists and
// is writable. Checked when a node starts, so that a bad path is a parameter error, not a result
// lost at the end.
bool can_create_file(const std::string& path);

}  // namespace granular_langevin::core
