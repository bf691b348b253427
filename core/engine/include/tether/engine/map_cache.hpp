// The map-model cache: a registration backend's model of a prior map (a voxel map of Gaussians,
// an NDT grid) is built once and kept in a binary file next to the map, so that a restart with
// the same map and the same backend parameters loads it in a fraction of the build time.
//
// Key: the map file's identity (absolute path, size, modification time and a hash of its first
// and last 64 KiB) and the backend's target_fingerprint(). Either changing means a rebuild.
// The cache file is
//   <map_path>.<16 hex digits of hash(fingerprint)>.tmapcache
// so caches for several backends or parameter sets of one map coexist; stale ones are simply
// never read again and may be deleted at any time.
//
// Failure policy: the cache is an optimization, never a source of truth. A missing, stale,
// truncated or corrupt cache is rebuilt; a cache that cannot be written is reported in
// MapCacheReport::warning and the freshly built model is returned anyway. Only a map that
// cannot be read or a model that cannot be built is an error.
//
// Thread safety: a function of its arguments; concurrent calls for the same map are safe (the
// cache is written to a temporary file and renamed into place, so readers see a whole file or
// none).
#pragma once

#include <tether/registration.hpp>
#include <tether/status.hpp>
#include <tether/types.hpp>

#include <functional>
#include <memory>
#include <string>

namespace tether {

/// Reads the map cloud; called only when the model has to be (re)built.
using MapLoader = std::function<Result<PointCloud>(const std::string& map_path)>;

struct MapCacheOptions {
  std::string cache_path;   ///< "" = next to the map (see above); else this exact file
  bool read_cache = true;   ///< false: always rebuild (the cache is still written if write_cache)
  bool write_cache = true;  ///< false: never write a cache file
};

/// What load_or_build_map_target did.
struct MapCacheReport {
  bool loaded_from_cache = false;  ///< the model came from the cache file
  bool cache_written = false;      ///< a new cache file was written
  std::string cache_path;          ///< the cache file used (read or written)
  std::string rebuild_reason;      ///< why the cache was not used ("" when it was)
  std::string warning;             ///< a problem that did not stop us (cache not writable, ...)
  double elapsed_ms = 0.0;         ///< [ms] total time of the call
};

/// The cache file that load_or_build_map_target uses by default for this map and backend.
std::string default_map_cache_path(const RegistrationBackend& backend, const std::string& map_path);

/// Loads the backend's target model of the map at `map_path` from its cache, or builds it with
/// backend.build_target(loader(map_path)) and writes the cache. `loader` defaults to
/// tether::read_point_cloud. Backends whose save_target() returns kUnsupported are built every
/// time (with a warning). Returns the model or the error of reading the map / building it.
Result<std::shared_ptr<const TargetModel>> load_or_build_map_target(const RegistrationBackend& backend,
                                                                    const std::string& map_path,
                                                                    const MapLoader& loader = nullptr,
                                                                    const MapCacheOptions& options = {},
                                                                    MapCacheReport* report = nullptr);

}  // namespace tether
