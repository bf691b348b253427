// The cache of a global localizer's map preprocessing (score grid and bound pyramid), in one
// binary file per map and parameter set:
//   <cache_path>.<module>.<16 hex digits of hash(key)>.tglobal
// The key names the module, its format, every parameter that shapes the pyramid and a hash of the
// map's points, so another map or other parameters never read a stale file. The file holds the
// key again (checked on load), the payload and its checksum; anything that does not match is
// reported as a reason to rebuild, never as an error. Writes go to a temporary file that is
// renamed into place, so concurrent readers see a whole file or none.
#pragma once

#include "branch_and_bound.hpp"

#include <tether/status.hpp>
#include <tether/types.hpp>

#include <unistd.h>

#include <atomic>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

namespace tether::global {

inline std::uint64_t fnv1a(const void* data, std::size_t size, std::uint64_t hash = 0xcbf29ce484222325ull) {
  const auto* bytes = static_cast<const unsigned char*>(data);
  for (std::size_t i = 0; i < size; ++i) {
    hash ^= bytes[i];
    hash *= 0x100000001b3ull;
  }
  return hash;
}

/// A hash of the map's point coordinates (word-wise mixing: ~1 ns per point).
inline std::uint64_t hash_points(const PointCloud& map) {
  std::uint64_t h = 0x9e3779b97f4a7c15ull ^ map.points.size();
  for (const Eigen::Vector3f& p : map.points) {
    std::uint32_t w[3];
    std::memcpy(w, p.data(), sizeof(w));
    for (std::uint32_t v : w) {
      h ^= v;
      h *= 0xff51afd7ed558ccdull;
      h ^= h >> 32;
    }
  }
  return h;
}

inline std::string hex16(std::uint64_t value) {
  char text[17];
  std::snprintf(text, sizeof(text), "%016llx", static_cast<unsigned long long>(value));
  return text;
}

inline std::string cache_file_name(const std::string& cache_path, const std::string& module, const std::string& key) {
  return cache_path + "." + module + "." + hex16(fnv1a(key.data(), key.size())) + ".tglobal";
}

namespace detail {

constexpr char kCacheMagic[8] = {'T', 'G', 'L', 'O', 'B', 'A', 'L', '1'};

template <typename T>
void put(std::string& out, const T& value) {
  out.append(reinterpret_cast<const char*>(&value), sizeof(T));
}

template <typename T>
bool get(const std::string& in, std::size_t& pos, T& value) {
  if (pos > in.size() || in.size() - pos < sizeof(T)) return false;
  std::memcpy(&value, in.data() + pos, sizeof(T));
  pos += sizeof(T);
  return true;
}

}  // namespace detail

/// Writes `pyramid` (and the module's `extra` bytes) under `key` to `file`. Returns an I/O error when the file cannot be written.
template <int D>
Status save_pyramid(const std::string& file, const std::string& key, const bnb::Pyramid<D>& pyramid,
                    const std::string& extra = {}) {
  std::string payload;
  detail::put(payload, static_cast<std::uint32_t>(D));
  detail::put(payload, static_cast<std::uint32_t>(pyramid.levels.size()));
  detail::put(payload, static_cast<std::uint32_t>(pyramid.sliding_levels));
  for (const bnb::Grid<D>& g : pyramid.levels) {
    for (int a = 0; a < D; ++a) detail::put(payload, static_cast<std::int32_t>(g.min[a]));
    for (int a = 0; a < D; ++a) detail::put(payload, static_cast<std::int32_t>(g.size[a]));
    payload.append(reinterpret_cast<const char*>(g.values.data()), g.values.size());
  }
  detail::put(payload, static_cast<std::uint64_t>(extra.size()));
  payload += extra;
  static std::atomic<unsigned> counter{0};
  const std::string temporary = file + ".tmp." + std::to_string(::getpid()) + "." + std::to_string(counter.fetch_add(1));
  {
    std::ofstream out(temporary, std::ios::binary | std::ios::trunc);
    if (!out) return Status::error(Status::Code::kIoError, temporary + ": cannot open for writing");
    std::string header(detail::kCacheMagic, sizeof(detail::kCacheMagic));
    detail::put(header, static_cast<std::uint64_t>(key.size()));
    header += key;
    detail::put(header, static_cast<std::uint64_t>(payload.size()));
    out.write(header.data(), static_cast<std::streamsize>(header.size()));
    out.write(payload.data(), static_cast<std::streamsize>(payload.size()));
    const std::uint64_t checksum = fnv1a(payload.data(), payload.size());
    out.write(reinterpret_cast<const char*>(&checksum), sizeof(checksum));
    out.flush();
    if (!out) {
      std::error_code ec;
      std::filesystem::remove(temporary, ec);
      return Status::error(Status::Code::kIoError, temporary + ": write failed");
    }
  }
  std::error_code ec;
  std::filesystem::rename(temporary, file, ec);
  if (ec) {
    std::filesystem::remove(temporary, ec);
    return Status::error(Status::Code::kIoError, file + ": cannot move the cache into place (" + ec.message() + ")");
  }
  return Status::ok();
}

/// Reads the pyramid stored under `key` in `file`: kNotFound when there is no file, another error
/// (with the reason) when it is stale, truncated or corrupt.
template <int D>
Status load_pyramid(const std::string& file, const std::string& key, bnb::Pyramid<D>& pyramid,
                    std::string* extra = nullptr) {
  std::ifstream in(file, std::ios::binary);
  if (!in) return Status::error(Status::Code::kNotFound, file + ": no cache file");
  std::ostringstream buffer;
  buffer << in.rdbuf();
  const std::string data = buffer.str();
  const auto corrupt = [&](const std::string& why) { return Status::error(Status::Code::kParseError, file + ": " + why); };
  if (data.size() < sizeof(detail::kCacheMagic) || std::memcmp(data.data(), detail::kCacheMagic, sizeof(detail::kCacheMagic)) != 0) {
    return corrupt("not a global localizer cache (bad magic)");
  }
  std::size_t pos = sizeof(detail::kCacheMagic);
  std::uint64_t key_size = 0, payload_size = 0;
  if (!detail::get(data, pos, key_size) || key_size > data.size() - pos) return corrupt("truncated header");
  if (data.compare(pos, key_size, key) != 0 || key_size != key.size()) {
    return Status::error(Status::Code::kInvalidArgument, file + ": built for another map or other parameters");
  }
  pos += key_size;
  if (!detail::get(data, pos, payload_size) || payload_size + sizeof(std::uint64_t) != data.size() - pos) {
    return corrupt("truncated or oversized payload");
  }
  const std::string payload = data.substr(pos, payload_size);
  std::uint64_t checksum = 0;
  pos += payload_size;
  detail::get(data, pos, checksum);
  if (checksum != fnv1a(payload.data(), payload.size())) return corrupt("checksum mismatch (corrupt)");

  std::size_t p = 0;
  std::uint32_t dims = 0, levels = 0, sliding = 0;
  if (!detail::get(payload, p, dims) || dims != D || !detail::get(payload, p, levels) || levels == 0 || levels > 32 ||
      !detail::get(payload, p, sliding) || sliding >= levels) {
    return corrupt("bad pyramid header");
  }
  bnb::Pyramid<D> loaded;
  loaded.sliding_levels = static_cast<int>(sliding);
  for (std::uint32_t l = 0; l < levels; ++l) {
    bnb::Index<D> first{}, cells{};
    std::size_t count = 1;
    for (int a = 0; a < D; ++a) {
      std::int32_t v = 0;
      if (!detail::get(payload, p, v)) return corrupt("truncated level header");
      first[a] = v;
    }
    for (int a = 0; a < D; ++a) {
      std::int32_t v = 0;
      if (!detail::get(payload, p, v) || v <= 0 || v > (1 << 24)) return corrupt("bad level size");
      cells[a] = v;
      count *= static_cast<std::size_t>(v);
    }
    if (count > payload.size() - p) return corrupt("truncated level data");
    bnb::Grid<D> g;
    g.min = first;
    g.size = cells;
    g.values.assign(payload.begin() + static_cast<std::ptrdiff_t>(p), payload.begin() + static_cast<std::ptrdiff_t>(p + count));
    p += count;
    loaded.levels.push_back(std::move(g));
  }
  std::uint64_t extra_size = 0;
  if (!detail::get(payload, p, extra_size) || extra_size != payload.size() - p) return corrupt("bad trailer");
  if (extra != nullptr) *extra = payload.substr(p);
  pyramid = std::move(loaded);
  return Status::ok();
}

}  // namespace tether::global
