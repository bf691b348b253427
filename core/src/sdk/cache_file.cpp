#include <tether/cache_file.hpp>
#include <tether/voxel_hash.hpp>

#include <Eigen/Cholesky>

#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <functional>
#include <sstream>

namespace tether {

namespace fs = std::filesystem;

std::uint64_t fnv1a(const void* data, std::size_t size, std::uint64_t hash) {
  const auto* bytes = static_cast<const unsigned char*>(data);
  for (std::size_t i = 0; i < size; ++i) {
    hash ^= bytes[i];
    hash *= 0x100000001b3ull;
  }
  return hash;
}

std::string hex16(std::uint64_t value) {
  char text[17];
  std::snprintf(text, sizeof(text), "%016llx", static_cast<unsigned long long>(value));
  return text;
}

Status write_cache_file(const std::string& path, const char (&magic)[8], const std::string& key, const std::string& payload) {
  static std::atomic<unsigned> counter{0};
  const std::string temporary = path + ".tmp." + std::to_string(::getpid()) + "." + std::to_string(counter.fetch_add(1));
  {
    std::ofstream out(temporary, std::ios::binary | std::ios::trunc);
    if (!out) return Status::error(Status::Code::kIoError, temporary + ": cannot open for writing");
    out.write(magic, sizeof(magic));
    write_pod(out, static_cast<std::uint64_t>(key.size()));
    out.write(key.data(), static_cast<std::streamsize>(key.size()));
    write_pod(out, static_cast<std::uint64_t>(payload.size()));
    out.write(payload.data(), static_cast<std::streamsize>(payload.size()));
    write_pod(out, fnv1a(payload.data(), payload.size()));
    out.flush();
    if (!out) {
      std::error_code ec;
      fs::remove(temporary, ec);
      return Status::error(Status::Code::kIoError, temporary + ": write failed");
    }
  }
  std::error_code ec;
  fs::rename(temporary, path, ec);
  if (ec) {
    fs::remove(temporary, ec);
    return Status::error(Status::Code::kIoError, path + ": cannot move the cache into place (" + ec.message() + ")");
  }
  return Status::ok();
}

Result<std::string> read_cache_file(const std::string& path, const char (&magic)[8], const std::string& key) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return Status::error(Status::Code::kNotFound, path + ": no cache file");
  const auto corrupt = [&](const std::string& why) { return Status::error(Status::Code::kParseError, path + ": " + why); };
  char stored_magic[sizeof(magic)];
  in.read(stored_magic, sizeof(stored_magic));
  if (!in || std::memcmp(stored_magic, magic, sizeof(magic)) != 0) return corrupt("not a cache of this kind and version");
  std::error_code ec;
  const std::uintmax_t file_size = fs::file_size(path, ec);
  if (ec) return corrupt("cannot stat");
  std::uint64_t key_size = 0;
  if (!read_pod(in, key_size) || key_size > file_size) return corrupt("truncated header");
  std::string stored_key(static_cast<std::size_t>(key_size), '\0');
  in.read(stored_key.data(), static_cast<std::streamsize>(key_size));
  if (!in) return corrupt("truncated header");
  if (stored_key != key)
    return Status::error(Status::Code::kInvalidArgument, path + ": built for another map or other parameters");
  std::uint64_t payload_size = 0;
  if (!read_pod(in, payload_size)) return corrupt("truncated header");
  const std::uintmax_t expected = sizeof(magic) + 2 * sizeof(std::uint64_t) + key_size + payload_size + sizeof(std::uint64_t);
  if (payload_size > file_size || expected != file_size) return corrupt("truncated or oversized payload");
  std::string payload(static_cast<std::size_t>(payload_size), '\0');
  in.read(payload.data(), static_cast<std::streamsize>(payload_size));
  std::uint64_t checksum = 0;
  if (!in || !read_pod(in, checksum)) return corrupt("truncated payload");
#ifndef FUZZING_BUILD_MODE_UNSAFE_FOR_PRODUCTION  // a fuzzer cannot forge the checksum (tests/fuzz)
  if (checksum != fnv1a(payload.data(), payload.size())) return corrupt("checksum mismatch (corrupt)");
#endif
  return payload;
}

void write_model_header(std::ostream& out, const char (&magic)[8], const std::string& fingerprint) {
  out.write(magic, sizeof(magic));
  write_pod(out, static_cast<std::uint64_t>(fingerprint.size()));
  out.write(fingerprint.data(), static_cast<std::streamsize>(fingerprint.size()));
}

Status read_model_header(std::istream& in, const char (&magic)[8], const std::string& fingerprint, const std::string& what) {
  char stored[sizeof(magic)];
  in.read(stored, sizeof(stored));
  if (!in || std::memcmp(stored, magic, sizeof(magic)) != 0) {
    return Status::error(Status::Code::kParseError, what + ": not a " + what + " target of this format (bad magic)");
  }
  std::uint64_t length = 0;
  if (!read_pod(in, length) || length > 4096) return Status::error(Status::Code::kParseError, what + ": truncated target header");
  std::string stored_fingerprint(static_cast<std::size_t>(length), '\0');
  in.read(stored_fingerprint.data(), static_cast<std::streamsize>(length));
  if (!in) return Status::error(Status::Code::kParseError, what + ": truncated target header");
  if (stored_fingerprint != fingerprint) {
    return Status::error(Status::Code::kInvalidArgument,
                         what + ": the target was built with other parameters (" + stored_fingerprint + ")");
  }
  return Status::ok();
}

void write_voxel_level(std::ostream& out, double resolution, const std::vector<std::uint64_t>& keys,
                       const std::vector<std::uint32_t>& first, const std::vector<Eigen::Vector3d>& means,
                       const std::vector<Eigen::Matrix3d>& matrices) {
  write_pod(out, resolution);
  write_pod(out, static_cast<std::uint64_t>(keys.size()));
  write_pod(out, static_cast<std::uint64_t>(means.size()));
  write_pods(out, keys);
  write_pods(out, first);
  for (std::size_t i = 0; i < means.size(); ++i) {
    const Eigen::Matrix3d& A = matrices[i];
    const double values[9] = {means[i].x(), means[i].y(), means[i].z(), A(0, 0), A(0, 1), A(0, 2), A(1, 1), A(1, 2), A(2, 2)};
    out.write(reinterpret_cast<const char*>(values), sizeof(values));
  }
}

Status read_voxel_level(std::istream& in, StoredVoxelLevel& level, const std::string& what) {
  const auto bad = [&](const std::string& why) {
    return Status::error(Status::Code::kParseError, what + ": " + why + " in the target");
  };
  std::uint64_t count = 0;
  std::uint64_t num_gaussians = 0;
  if (!read_pod(in, level.resolution) || !read_pod(in, count) || !read_pod(in, num_gaussians) ||
      !(level.resolution >= 1e-4 && level.resolution <= 1e4) || count > (1ull << 31) || num_gaussians < count ||
      num_gaussians > (1ull << 34)) {
    return bad("bad level header");
  }
  if (!read_pods(in, static_cast<std::size_t>(count), level.keys) ||
      !read_pods(in, static_cast<std::size_t>(count) + 1, level.first)) {
    return bad("truncated voxel data");
  }
  if (level.first.front() != 0 || level.first.back() != num_gaussians ||
      std::adjacent_find(level.first.begin(), level.first.end(), std::greater_equal<std::uint32_t>()) != level.first.end()) {
    return bad("bad voxel offsets");
  }
  for (std::uint64_t key : level.keys) {
    if (key >> 63 != 0) return bad("a bad voxel key");  // 3 x 21 bits; the top bit is the index's empty marker
  }
  // Grown as the Gaussians are read (a count from a corrupt file must not take the memory first).
  const std::size_t expected = static_cast<std::size_t>(num_gaussians);
  level.means.clear();
  level.matrices.clear();
  level.means.reserve(std::min<std::size_t>(expected, 1 << 16));
  level.matrices.reserve(std::min<std::size_t>(expected, 1 << 16));
  // What a backend built, and the evaluation relies on: each Gaussian's mean in (or next to) its
  // voxel, and a symmetric positive semi-definite matrix of bounded size. A payload that breaks
  // that would give non-finite registration terms, checksum or not.
  constexpr double kMaxMatrixEntry = 1e12;
  std::size_t voxel = 0;
  for (std::size_t i = 0; i < expected; ++i) {
    double v[9];
    in.read(reinterpret_cast<char*>(v), sizeof(v));
    if (!in) return bad("truncated Gaussians");
    level.means.emplace_back(v[0], v[1], v[2]);
    level.matrices.emplace_back();
    level.matrices[i] << v[3], v[4], v[5], v[4], v[6], v[7], v[5], v[7], v[8];
    if (!level.means[i].allFinite() || !level.matrices[i].allFinite()) return bad("a non-finite Gaussian");
    while (level.first[voxel + 1] <= i) ++voxel;
    const std::uint64_t key = level.keys[voxel];
    const std::uint64_t mask = (1ull << 21) - 1;
    const std::int64_t cell[3] = {static_cast<std::int64_t>(key & mask) - kVoxelCoordLimit,
                                  static_cast<std::int64_t>((key >> 21) & mask) - kVoxelCoordLimit,
                                  static_cast<std::int64_t>((key >> 42) & mask) - kVoxelCoordLimit};
    for (int a = 0; a < 3; ++a) {
      const double at = level.means[i][a] / level.resolution;
      if (!(at >= static_cast<double>(cell[a] - 1) && at <= static_cast<double>(cell[a] + 2)))
        return bad("a Gaussian outside its voxel");
    }
    if (level.matrices[i].cwiseAbs().maxCoeff() > kMaxMatrixEntry) return bad("an oversized Gaussian");
    const Eigen::LDLT<Eigen::Matrix3d> ldlt(level.matrices[i]);
    if (ldlt.info() != Eigen::Success || !ldlt.isPositive()) return bad("a Gaussian that is not positive semi-definite");
  }
  return Status::ok();
}

}  // namespace tether
