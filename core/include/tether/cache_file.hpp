// What every cache next to a map is made of (the registration model, a global localizer's
// pyramid): a file with a magic, the key it was built for, a payload and the payload's checksum,
// written to a temporary file and renamed into place so that a concurrent reader sees a whole
// file or none; and the plain binary values inside payloads. A cache that does not match (another
// key, an older format, a half-written or corrupt file) is a reason to rebuild, never to trust it.
#pragma once

#include <tether/status.hpp>

#include <Eigen/Core>

#include <algorithm>
#include <cstdint>
#include <cstring>
#include <istream>
#include <ostream>
#include <string>
#include <type_traits>
#include <vector>

namespace tether {

/// 64-bit FNV-1a of `size` bytes, continuing from `hash`.
std::uint64_t fnv1a(const void* data, std::size_t size, std::uint64_t hash = 0xcbf29ce484222325ull);

/// `value` as 16 lowercase hex digits.
std::string hex16(std::uint64_t value);

/// Writes `payload` under `key` to `path` (via a temporary file renamed into place).
Status write_cache_file(const std::string& path, const char (&magic)[8], const std::string& key, const std::string& payload);

/// The payload stored under `key` in `path`. kNotFound: no file; kInvalidArgument: built for
/// another key; kParseError: another format (magic), truncated, oversized or corrupt (checksum).
Result<std::string> read_cache_file(const std::string& path, const char (&magic)[8], const std::string& key);

/// Plain values in the machine's byte order (a cache from another machine fails its magic or key).
template <typename T>
void write_pod(std::ostream& out, const T& value) {
  static_assert(std::is_trivially_copyable_v<T>);
  out.write(reinterpret_cast<const char*>(&value), sizeof(T));
}

template <typename T>
bool read_pod(std::istream& in, T& value) {
  static_assert(std::is_trivially_copyable_v<T>);
  in.read(reinterpret_cast<char*>(&value), sizeof(T));
  return static_cast<bool>(in);
}

template <typename T>
void write_pods(std::ostream& out, const std::vector<T>& values) {
  static_assert(std::is_trivially_copyable_v<T>);
  out.write(reinterpret_cast<const char*>(values.data()), static_cast<std::streamsize>(values.size() * sizeof(T)));
}

/// Reads `count` values; false when the stream ends first. The memory grows with what is read,
/// so that a count from a corrupt file costs no more than the bytes that are there.
template <typename T>
bool read_pods(std::istream& in, std::size_t count, std::vector<T>& values) {
  static_assert(std::is_trivially_copyable_v<T>);
  constexpr std::size_t kChunk = (std::size_t(1) << 20) / sizeof(T) + 1;
  values.clear();
  while (values.size() < count) {
    const std::size_t at = values.size();
    const std::size_t n = std::min(kChunk, count - at);
    values.resize(at + n);
    in.read(reinterpret_cast<char*>(values.data() + at), static_cast<std::streamsize>(n * sizeof(T)));
    if (!in) return false;
  }
  return true;
}

/// A model's own header inside a payload: an 8-byte magic and the fingerprint of the parameters
/// it was built with (RegistrationBackend::target_fingerprint()).
void write_model_header(std::ostream& out, const char (&magic)[8], const std::string& fingerprint);

/// Checks the header written by write_model_header; errors start with `what` ("vgicp", ...).
Status read_model_header(std::istream& in, const char (&magic)[8], const std::string& fingerprint, const std::string& what);

/// One voxel level of Gaussians as the registration backends store it: per voxel its key and the
/// offset of its first Gaussian, per Gaussian a mean and a symmetric 3x3 matrix (a covariance, or
/// its inverse).
struct StoredVoxelLevel {
  double resolution = 0.0;                ///< [m]
  std::vector<std::uint64_t> keys;        ///< per voxel
  std::vector<std::uint32_t> first;       ///< per voxel + 1, strictly increasing, from 0 to means.size()
  std::vector<Eigen::Vector3d> means;     ///< per Gaussian
  std::vector<Eigen::Matrix3d> matrices;  ///< per Gaussian, symmetric
};

void write_voxel_level(std::ostream& out, double resolution, const std::vector<std::uint64_t>& keys,
                       const std::vector<std::uint32_t>& first, const std::vector<Eigen::Vector3d>& means,
                       const std::vector<Eigen::Matrix3d>& matrices);

/// Reads a level written by write_voxel_level, checking its counts, offsets and values; errors
/// start with `what`.
Status read_voxel_level(std::istream& in, StoredVoxelLevel& level, const std::string& what);

}  // namespace tether
