// Fuzzes the map cache as core reads it back (map_cache.cpp): the framing of tether/cache_file.hpp
// (magic, key, payload, checksum), then the registration backend's load_target() on the payload,
// and an evaluation of a small scan against what loaded. Built once per backend: TETHER_FUZZ_MODULE
// names it (vgicp, ndt); the backend's source is compiled in and created through its module entry.
//
// TETHER_FUZZ_WRITE_SEEDS=<folder> makes the target write its seeds there and exit: caches of
// targets built from a small synthetic map, whole and with the backend's default parameters.
#include "fuzz_file.hpp"

#include <tether/cache_file.hpp>
#include <tether/log.hpp>
#include <tether/module.hpp>
#include <tether/registration.hpp>

#include <cmath>
#include <cstdio>
#include <memory>
#include <sstream>

extern "C" const tether_module_descriptor* tether_module_entry(void);

namespace {

// map_cache.cpp's magic and a fixed key (the real key is the map file's identity).
constexpr char kMagic[8] = {'T', 'M', 'A', 'P', 'C', 'A', 'C', '2'};
const std::string kKey = "tether-map-cache/1\nfuzz\n";

tether::RegistrationBackend& backend() {
  static tether::RegistrationBackend* const instance = [] {
    spdlog::set_level(spdlog::level::off);
    const tether_module_descriptor* d = tether_module_entry();
    char error[256] = {};
    tether::ParamTable table;
    if (d->describe(&table, error, sizeof(error)) != 0) std::abort();
    auto* b = static_cast<tether::RegistrationBackend*>(d->create(error, sizeof(error)));
    if (b == nullptr) std::abort();
    tether::ModuleContext context;
    context.instance_name = d->name;
    if (!b->configure(tether::with_defaults(tether::Config::parse("{}"), table), context)) std::abort();
    return b;
  }();
  return *instance;
}

// Three walls and a floor, 0.1 m apart, around the origin.
tether::PointCloud synthetic_map(int n) {
  tether::PointCloud cloud;
  for (int i = 0; i < n; ++i) {
    for (int j = 0; j < n; ++j) {
      const float u = -2.0f + 4.0f * static_cast<float>(i) / static_cast<float>(n);
      const float v = 4.0f * static_cast<float>(j) / static_cast<float>(n);
      cloud.points.emplace_back(u, v - 2.0f, 0.0f);
      cloud.points.emplace_back(2.0f, u, v * 0.5f);
      cloud.points.emplace_back(u, 2.0f, v * 0.5f);
      cloud.points.emplace_back(-2.0f, u + 0.05f * v, v * 0.5f);
    }
  }
  return cloud;
}

const tether::SourceModel& scan() {
  static const std::shared_ptr<const tether::SourceModel> source = [] {
    auto built = backend().build_source(synthetic_map(12));
    if (!built) std::abort();
    return *built;
  }();
  return *source;
}

}  // namespace

extern "C" int LLVMFuzzerInitialize(int*, char***) {
  const char* seeds = std::getenv("TETHER_FUZZ_WRITE_SEEDS");
  if (seeds == nullptr) return 0;
  for (int n : {8, 20}) {
    auto target = backend().build_target(synthetic_map(n));
    if (!target) std::abort();
    std::ostringstream payload;
    if (!backend().save_target(**target, payload)) std::abort();
    const std::string file = std::string(seeds) + "/" + TETHER_FUZZ_MODULE + "_" + std::to_string(n) + ".tmapcache";
    if (!tether::write_cache_file(file, kMagic, kKey, payload.str())) std::abort();
  }
  std::exit(0);
}

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  tether::RegistrationBackend& b = backend();
  const tether::SourceModel& source = scan();
  const std::string path = tether::fuzz::as_file(data, size, ".tmapcache");
  auto payload = tether::read_cache_file(path, kMagic, kKey);
  if (!payload) return 0;
  std::istringstream in(*payload);
  auto target = b.load_target(in);
  if (!target) return 0;
  // What loaded is trusted from here on: it must answer like a built target.
  tether::RegistrationTerms terms;
  tether::Isometry3 T = tether::Isometry3::Identity();
  T.translation() = tether::Vector3(0.05, -0.03, 0.02);
  if (!b.evaluate(**target, source, T, terms)) return 0;
  if (!std::isfinite(terms.cost) || !terms.gradient.allFinite() || !terms.hessian.allFinite()) std::abort();
  return 0;
}
