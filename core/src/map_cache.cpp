#include <tether/io.hpp>
#include <tether/map_cache.hpp>

#include <unistd.h>

#include <atomic>
#include <chrono>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>

namespace tether {

namespace {

namespace fs = std::filesystem;

constexpr char kMagic[8] = {'T', 'M', 'A', 'P', 'C', 'A', 'C', 'H'};
constexpr std::uint32_t kFormatVersion = 1;
constexpr std::size_t kHashedBytes = 64 * 1024;  // from each end of the map file

std::uint64_t fnv1a(const char* data, std::size_t size, std::uint64_t hash = 0xcbf29ce484222325ull) {
  for (std::size_t i = 0; i < size; ++i) {
    hash ^= static_cast<unsigned char>(data[i]);
    hash *= 0x100000001b3ull;
  }
  return hash;
}

std::string hex16(std::uint64_t value) {
  char text[17];
  std::snprintf(text, sizeof(text), "%016llx", static_cast<unsigned long long>(value));
  return text;
}

/// The map file's identity as text, or the reason it cannot be read.
Result<std::string> map_identity(const std::string& map_path) {
  std::error_code ec;
  const fs::path absolute = fs::weakly_canonical(fs::absolute(map_path, ec), ec);
  if (ec || !fs::is_regular_file(absolute, ec)) {
    return Status::error(Status::Code::kNotFound, map_path + ": no such map file");
  }
  const std::uintmax_t size = fs::file_size(absolute, ec);
  if (ec) return Status::error(Status::Code::kIoError, map_path + ": cannot stat: " + ec.message());
  const auto mtime = fs::last_write_time(absolute, ec);
  if (ec) return Status::error(Status::Code::kIoError, map_path + ": cannot stat: " + ec.message());
  std::ifstream in(absolute, std::ios::binary);
  if (!in) return Status::error(Status::Code::kIoError, map_path + ": cannot open");
  std::string head(static_cast<std::size_t>(std::min<std::uintmax_t>(size, kHashedBytes)), '\0');
  in.read(head.data(), static_cast<std::streamsize>(head.size()));
  std::uint64_t hash = fnv1a(head.data(), head.size());
  if (size > kHashedBytes) {
    std::string tail(static_cast<std::size_t>(std::min<std::uintmax_t>(size - kHashedBytes, kHashedBytes)), '\0');
    in.seekg(static_cast<std::streamoff>(size - tail.size()));
    in.read(tail.data(), static_cast<std::streamsize>(tail.size()));
    hash = fnv1a(tail.data(), tail.size(), hash);
  }
  if (!in) return Status::error(Status::Code::kIoError, map_path + ": read failed");
  std::ostringstream out;
  out << "path=" << absolute.string() << "\nsize=" << size << "\nmtime=" << mtime.time_since_epoch().count()
      << "\ncontent=" << hex16(hash) << "\n";
  return out.str();
}

template <typename T>
void write_pod(std::ostream& out, const T& value) {
  out.write(reinterpret_cast<const char*>(&value), sizeof(T));
}

template <typename T>
bool read_pod(std::istream& in, T& value) {
  in.read(reinterpret_cast<char*>(&value), sizeof(T));
  return static_cast<bool>(in);
}

/// The model stored in `cache_path` under `key`, or why there is none usable.
Result<std::shared_ptr<const TargetModel>> read_cache(const RegistrationBackend& backend, const std::string& cache_path,
                                                      const std::string& key) {
  std::ifstream in(cache_path, std::ios::binary);
  if (!in) return Status::error(Status::Code::kNotFound, "no cache file " + cache_path);
  char magic[sizeof(kMagic)];
  std::uint32_t version = 0;
  in.read(magic, sizeof(magic));
  if (!in || std::memcmp(magic, kMagic, sizeof(kMagic)) != 0 || !read_pod(in, version) || version != kFormatVersion) {
    return Status::error(Status::Code::kParseError, cache_path + ": not a map cache of this version");
  }
  std::uint64_t key_size = 0;
  if (!read_pod(in, key_size) || key_size > (1u << 20)) return Status::error(Status::Code::kParseError, cache_path + ": truncated");
  std::string stored_key(static_cast<std::size_t>(key_size), '\0');
  in.read(stored_key.data(), static_cast<std::streamsize>(key_size));
  if (!in) return Status::error(Status::Code::kParseError, cache_path + ": truncated");
  if (stored_key != key) return Status::error(Status::Code::kInvalidArgument, cache_path + ": built for another map file or parameters");
  std::uint64_t payload_size = 0;
  if (!read_pod(in, payload_size)) return Status::error(Status::Code::kParseError, cache_path + ": truncated");
  std::error_code ec;
  const std::uintmax_t file_size = fs::file_size(cache_path, ec);
  if (ec || payload_size > file_size) return Status::error(Status::Code::kParseError, cache_path + ": truncated");
  std::string payload(static_cast<std::size_t>(payload_size), '\0');
  in.read(payload.data(), static_cast<std::streamsize>(payload_size));
  std::uint64_t checksum = 0;
  if (!in || !read_pod(in, checksum)) return Status::error(Status::Code::kParseError, cache_path + ": truncated");
  if (checksum != fnv1a(payload.data(), payload.size())) {
    return Status::error(Status::Code::kParseError, cache_path + ": checksum mismatch (corrupt)");
  }
  std::istringstream model(payload);
  auto loaded = backend.load_target(model);
  if (!loaded) return Status::error(loaded.status().code(), cache_path + ": " + loaded.status().message());
  return loaded;
}

Status write_cache(const RegistrationBackend& backend, const TargetModel& target, const std::string& cache_path,
                   const std::string& key) {
  std::ostringstream model;
  Status status = backend.save_target(target, model);
  if (!status) return status;
  const std::string payload = model.str();
  static std::atomic<unsigned> counter{0};
  const std::string temporary =
      cache_path + ".tmp." + std::to_string(::getpid()) + "." + std::to_string(counter.fetch_add(1));
  {
    std::ofstream out(temporary, std::ios::binary | std::ios::trunc);
    if (!out) return Status::error(Status::Code::kIoError, temporary + ": cannot open for writing");
    out.write(kMagic, sizeof(kMagic));
    write_pod(out, kFormatVersion);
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
  fs::rename(temporary, cache_path, ec);
  if (ec) {
    fs::remove(temporary, ec);
    return Status::error(Status::Code::kIoError, cache_path + ": cannot move the cache into place");
  }
  return Status::ok();
}

}  // namespace

std::string default_map_cache_path(const RegistrationBackend& backend, const std::string& map_path) {
  const std::string fingerprint = backend.target_fingerprint();
  return map_path + "." + hex16(fnv1a(fingerprint.data(), fingerprint.size())) + ".tmapcache";
}

Result<std::shared_ptr<const TargetModel>> load_or_build_map_target(const RegistrationBackend& backend,
                                                                    const std::string& map_path,
                                                                    const MapLoader& loader,
                                                                    const MapCacheOptions& options,
                                                                    MapCacheReport* report) {
  const auto start = std::chrono::steady_clock::now();
  MapCacheReport local;
  MapCacheReport& out = report != nullptr ? *report : local;
  out = MapCacheReport{};
  const auto finish = [&]() {
    out.elapsed_ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();
  };

  auto identity = map_identity(map_path);
  if (!identity) return identity.status();
  const std::string key = "tether-map-cache/1\n" + *identity + "fingerprint=" + backend.target_fingerprint() + "\n";
  out.cache_path = options.cache_path.empty() ? default_map_cache_path(backend, map_path) : options.cache_path;

  if (options.read_cache) {
    auto cached = read_cache(backend, out.cache_path, key);
    if (cached) {
      out.loaded_from_cache = true;
      finish();
      return cached;
    }
    out.rebuild_reason = cached.status().message();
  } else {
    out.rebuild_reason = "reading the cache is disabled";
  }

  auto cloud = loader ? loader(map_path) : read_point_cloud(map_path);
  if (!cloud) return cloud.status();
  auto target = backend.build_target(*cloud);
  if (!target) return Status::error(target.status().code(), map_path + ": " + target.status().message());

  if (options.write_cache) {
    const Status written = write_cache(backend, **target, out.cache_path, key);
    if (written) {
      out.cache_written = true;
    } else {
      out.warning = "map cache not written: " + written.message();
    }
  }
  finish();
  return target;
}

}  // namespace tether
