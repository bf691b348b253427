// Fuzzes source/rosbag2's storage layer on one file (TETHER_FUZZ_EXTENSION: .mcap or .db3, the
// seeds deciding which reader the input mostly reaches): open it, read every message of every
// topic, decode them.
#include "decode_ros2.hpp"
#include "fuzz_file.hpp"
#include "storage.hpp"

#include <tether/log.hpp>

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static const bool quiet = [] {
    spdlog::set_level(spdlog::level::off);
    return true;
  }();
  (void)quiet;
  auto opened = tether::ros2::open_storage(tether::fuzz::as_file(data, size, TETHER_FUZZ_EXTENSION));
  if (!opened) return 0;
  tether::ros2::StorageReader& storage = **opened;
  std::vector<std::string> topics;
  for (const auto& [topic, type] : storage.topics()) topics.push_back(topic);
  storage.select(topics);
  tether::ros2::RawMessage m;
  while (storage.next(m)) tether::fuzz::decode_ros2(m.type, m.data, m.size);
  return 0;
}
