#include "granular_langevin/ros/bag_structure.hpp"

#include <cstdint>
#include <cstring>
#include <fstream>
#include <map>
#include <set>
#include <stdexcept>
#include <utility>
#include <vector>

namespace granular_langevin::ros_wrappers {

namespace {

constexpr char kMagic[] = "#ROSBAG V2.0\n";
constexpr std::size_t kMagicLength = sizeof kMagic - 1;
// Record ops of format 2.0.
constexpr std::uint8_t kOpBagHeader = 0x03, kOpIndexData = 0x04, kOpChunk = 0x05, kOpChunkInfo = 0x06,
                       kOpConnection = 0x07;
// A compressed chunk expands at most this many times (bz2 and lz4 of a bag's messages stay far
// below it); a larger claimed size is damage, and rosbag would allocate it.
constexpr std::uint64_t kMaxExpansion = 256;

struct Record {
  std::uint64_t offset = 0, data_offset = 0;
  std::uint32_t data_length = 0;
  std::map<std::string, std::string> fields;
  std::uint8_t op() const {
    const auto it = fields.find("op");
    return it != fields.end() && it->second.size() == 1 ? std::uint8_t(it->second[0]) : 0;
  }
  template <class T>
  bool field(const char* name, T& value) const {
    const auto it = fields.find(name);
    if (it == fields.end() || it->second.size() != sizeof(T)) return false;
    std::memcpy(&value, it->second.data(), sizeof(T));  // little-endian, as the format and this machine
    return true;
  }
};

class Reader {
 public:
  explicit Reader(const std::string& path) : path_(path), in_(path, std::ios::binary) {
    in_.seekg(0, std::ios::end);
    size_ = std::uint64_t(in_.tellg());
  }
  std::uint64_t size() const { return size_; }
  bool read(std::uint64_t at, void* to, std::uint64_t n) {
    if (at + n > size_) return false;
    in_.seekg(std::streamoff(at));
    in_.read(static_cast<char*>(to), std::streamsize(n));
    return bool(in_);
  }
  [[noreturn]] void damaged(std::uint64_t at, const std::string& what) const {
    throw std::runtime_error(path_ + ": the bag's structure is damaged at byte " + std::to_string(at) + ": " + what +
                             "; not read (`rosbag reindex " + path_ + "` rebuilds a damaged index from whole chunks)");
  }
  // The record at `at`: its header's fields; the data skipped. Damage throws.
  Record record(std::uint64_t at) {
    Record r;
    r.offset = at;
    std::uint32_t header_length = 0;
    if (!read(at, &header_length, 4)) damaged(at, "a record's header length past the end of the file");
    std::vector<char> header(header_length);
    if (!read(at + 4, header.data(), header_length)) damaged(at, "a record's header past the end of the file");
    for (std::size_t i = 0; i < header.size();) {
      std::uint32_t field_length = 0;
      if (i + 4 > header.size()) damaged(at, "a header field's length cut short");
      std::memcpy(&field_length, header.data() + i, 4);
      if (field_length > header.size() - i - 4) damaged(at, "a header field longer than its header");
      const std::string field(header.data() + i + 4, field_length);
      const std::size_t eq = field.find('=');
      if (eq == std::string::npos) damaged(at, "a header field without '='");
      r.fields[field.substr(0, eq)] = field.substr(eq + 1);
      i += 4 + field_length;
    }
    r.data_offset = at + 4 + header_length + 4;
    if (!read(at + 4 + header_length, &r.data_length, 4) || r.data_offset + r.data_length > size_)
      damaged(at, "a record's data past the end of the file");
    return r;
  }

 private:
  std::string path_;
  std::ifstream in_;
  std::uint64_t size_ = 0;
};

}  // namespace

void check_bag_structure(const std::string& path) {
  Reader file(path);
  char magic[kMagicLength];
  if (!file.read(0, magic, kMagicLength) || std::memcmp(magic, kMagic, kMagicLength) != 0) return;  // rosbag names it
  const Record header = file.record(kMagicLength);
  std::uint64_t index_pos = 0;
  std::uint32_t chunk_count = 0, connection_count = 0;
  if (header.op() != kOpBagHeader || !header.field("index_pos", index_pos) ||
      !header.field("chunk_count", chunk_count) || !header.field("conn_count", connection_count))
    file.damaged(kMagicLength, "the bag header lacks its op, index_pos, chunk_count or conn_count");
  if (index_pos == 0) return;  // not indexed: rosbag says so, and reindex rebuilds it
  // The records before the index: chunks, each followed by its index data.
  std::set<std::uint64_t> chunks;
  std::set<std::uint32_t> connections;                           // ids the connection records declare
  std::vector<std::pair<std::uint64_t, std::uint32_t>> indexed;  // (offset, connection) an index record names
  const auto declare = [&](const Record& r) {
    std::uint32_t id = 0;
    if (!r.field("conn", id)) file.damaged(r.offset, "a connection record without its id");
    connections.insert(id);
  };
  std::uint64_t at = header.data_offset + header.data_length;
  while (at < index_pos) {
    const Record r = file.record(at);
    if (r.op() == kOpChunk) {
      std::uint32_t size = 0;
      const auto compression = r.fields.find("compression");
      if (!r.field("size", size) || compression == r.fields.end())
        file.damaged(at, "a chunk without its size or compression");
      if (compression->second == "none" ? size != r.data_length
                                        : std::uint64_t(size) > kMaxExpansion * r.data_length + 4096)
        file.damaged(at, "a chunk whose size (" + std::to_string(size) + " bytes) does not fit its " +
                             std::to_string(r.data_length) + " bytes of " + compression->second + " data");
      chunks.insert(at);
    } else if (r.op() == kOpIndexData) {
      std::uint32_t count = 0, connection = 0;
      if (!r.field("count", count) || std::uint64_t(count) * 12 != r.data_length || !r.field("conn", connection))
        file.damaged(at, "an index record whose count does not fit its data, or without its connection");
      indexed.emplace_back(at, connection);
    } else if (r.op() == kOpConnection) {  // format 2.0 also writes connections among the chunks
      declare(r);
    } else {
      file.damaged(at, "a record of op " + std::to_string(int(r.op())) + " among the chunks");
    }
    at = r.data_offset + r.data_length;
  }
  if (at != index_pos) file.damaged(index_pos, "the bag header's index position is inside a record");
  // The index: connections, then one chunk info per chunk, each pointing at a chunk.
  std::uint32_t infos = 0;
  while (at < file.size()) {
    const Record r = file.record(at);
    if (r.op() == kOpChunkInfo) {
      std::uint64_t chunk_pos = 0;
      std::uint32_t count = 0;
      if (!r.field("chunk_pos", chunk_pos) || !chunks.count(chunk_pos))
        file.damaged(at, "a chunk info pointing at byte " + std::to_string(chunk_pos) + ", where no chunk starts");
      if (!r.field("count", count) || std::uint64_t(count) * 8 != r.data_length)
        file.damaged(at, "a chunk info whose connection count does not fit its data");
      std::vector<std::uint32_t> pairs(2 * std::size_t(count));  // (connection, messages) per connection
      if (!pairs.empty() && !file.read(r.data_offset, pairs.data(), r.data_length))
        file.damaged(at, "a chunk info's data past the end of the file");
      for (std::size_t i = 0; i < pairs.size(); i += 2) indexed.emplace_back(at, pairs[i]);
      ++infos;
    } else if (r.op() == kOpConnection) {
      declare(r);
    } else {
      file.damaged(at, "a record of op " + std::to_string(int(r.op())) + " in the index");
    }
    at = r.data_offset + r.data_length;
  }
  // An index naming a connection no record declares would hide its messages from rosbag (it
  // files them under a connection nobody reads), and with them, say, every checksum.
  for (const auto& [offset, connection] : indexed)
    if (!connections.count(connection))
      file.damaged(offset,
                   "an index record of connection " + std::to_string(connection) + ", which the bag does not have");
  if (connections.size() != connection_count)
    file.damaged(kMagicLength, "the bag header counts " + std::to_string(connection_count) + " connections, the file " +
                                   std::to_string(connections.size()));
  if (infos != chunk_count || chunks.size() != chunk_count)
    file.damaged(index_pos, "the bag header counts " + std::to_string(chunk_count) + " chunks, the index " +
                                std::to_string(infos) + " and the file " + std::to_string(chunks.size()));
}

}  // namespace granular_langevin::ros_wrappers
