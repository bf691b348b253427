// The cache of a global localizer's map preprocessing (score grid and bound pyramid), in one
// binary file per map and parameter set:
//   <cache_path>.<module>.<16 hex digits of hash(key)>.tglobal
// The key names the module, its format, every parameter that shapes the pyramid and a hash of the
// map's points, so another map or other parameters never read a stale file. The framing (key,
// payload, checksum, written atomically) is tether/cache_file.hpp's; anything that does not match
// is reported as a reason to rebuild, never as an error.
#pragma once

#include "branch_and_bound.hpp"

#include <tether/cache_file.hpp>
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
  return write_cache_file(file, detail::kCacheMagic, key, payload);
}

/// Reads the pyramid stored under `key` in `file`: kNotFound when there is no file, another error
/// (with the reason) when it is stale, truncated or corrupt.
template <int D>
Status load_pyramid(const std::string& file, const std::string& key, bnb::Pyramid<D>& pyramid, std::string* extra = nullptr) {
  auto read = read_cache_file(file, detail::kCacheMagic, key);
  if (!read) return read.status();
  const std::string& payload = *read;
  const auto corrupt = [&](const std::string& why) { return Status::error(Status::Code::kParseError, file + ": " + why); };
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
    // Cell indices stay far from int's limits (min + size, and the search's offsets around it,
    // are ints), and the cell count is checked against the bytes left on every axis: a product
    // of D sizes of up to 2^24 each would wrap around and pass a check made once at the end.
    constexpr std::int32_t kMaxIndex = 1 << 28;
    for (int a = 0; a < D; ++a) {
      std::int32_t v = 0;
      if (!detail::get(payload, p, v)) return corrupt("truncated level header");
      if (v < -kMaxIndex || v > kMaxIndex) return corrupt("bad level origin");
      first[a] = v;
    }
    for (int a = 0; a < D; ++a) {
      std::int32_t v = 0;
      if (!detail::get(payload, p, v) || v <= 0 || v > (1 << 24)) return corrupt("bad level size");
      cells[a] = v;
      count *= static_cast<std::size_t>(v);
      if (count > payload.size() - p) return corrupt("truncated level data");
    }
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
