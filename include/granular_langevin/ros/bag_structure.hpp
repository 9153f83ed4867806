// The record structure of a ROS bag (format 2.0) checked before rosbag reads it: rosbag trusts
// the lengths and offsets it finds, and one that points into the wrong place (two chunks
// swapped, a chunk header's size flipped) makes it allocate what a damaged length says and abort
// the process on an assertion when that fails. Hand-written because rosbag offers no check: a
// scan of the record headers (the data is skipped), in one pass over the file.
#pragma once

#include <string>

namespace granular_langevin::ros_wrappers {

// Throws std::runtime_error naming the path, the offset and what is wrong when the file's records
// do not chain (a length past the end, a field without '='), a chunk's size does not fit its data,
// or the index (the bag header's index position, each chunk info's chunk position) points where no
// such record starts. A bag without an index (its writer cut short) passes: rosbag says so, and
// `rosbag reindex` rebuilds it. Files of another format pass too (rosbag names them).
void check_bag_structure(const std::string& path);

}  // namespace granular_langevin::ros_wrappers
