#include <tether/io.hpp>
#include <tether/engine/map_cache.hpp>

#include <tether/cache_file.hpp>

#include <unistd.h>

#include <atomic>
#include <chrono>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <new>
#include <sstream>

namespace tether {

namespace {

namespace fs = std::filesystem;

// The framing of tether/cache_file.hpp; the digit is the framing's version (1 had a version word).
constexpr char kMagic[8] = {'T', 'M', 'A', 'P', 'C', 'A', 'C', '2'};
constexpr std::size_t kHashedBytes = 64 * 1024;  // from each end of the map file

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

/// The model stored in `cache_path` under `key`, or why there is none usable.
Result<std::shared_ptr<const TargetModel>> read_cache(const RegistrationBackend& backend, const std::string& cache_path,
                                                      const std::string& key) {
  auto payload = read_cache_file(cache_path, kMagic, key);
  if (!payload) return payload.status();
  std::istringstream model(*payload);
  auto loaded = backend.load_target(model);
  if (!loaded) return Status::error(loaded.status().code(), cache_path + ": " + loaded.status().message());
  return loaded;
}

Status write_cache(const RegistrationBackend& backend, const TargetModel& target, const std::string& cache_path,
                   const std::string& key) {
  std::ostringstream model;
  Status status = backend.save_target(target, model);
  if (!status) return status;
  return write_cache_file(cache_path, kMagic, key, model.str());
}

}  // namespace

std::string default_map_cache_path(const RegistrationBackend& backend, const std::string& map_path) {
  const std::string fingerprint = backend.target_fingerprint();
  return map_path + "." + hex16(fnv1a(fingerprint.data(), fingerprint.size())) + ".tmapcache";
}

Result<std::shared_ptr<const TargetModel>> load_or_build_map_target(const RegistrationBackend& backend,
                                                                    const std::string& map_path, const MapLoader& loader,
                                                                    const MapCacheOptions& options, MapCacheReport* report) {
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
  Result<std::shared_ptr<const TargetModel>> target = Status::error(Status::Code::kInternal, "not built");
  try {
    target = backend.build_target(*cloud);
  } catch (const std::bad_alloc&) {
    return Status::error(Status::Code::kIoError, map_path + ": not enough memory to build the " + backend.target_fingerprint() +
                                                     " model of its " + std::to_string(cloud->size()) + " points");
  }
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
