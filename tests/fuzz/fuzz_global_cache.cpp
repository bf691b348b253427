// Fuzzes the global localizers' pyramid cache (global/common/pyramid_cache.hpp): the framing of
// tether/cache_file.hpp, then the pyramid, then the module's extra bytes: the first byte picks
// bbs2d's (a 2-D pyramid and its ground field) or bbs4d's (a 3-D pyramid, no extra bytes). What
// loads is read as the search reads it: every cell of every level, and cells around the grids.
//
// TETHER_FUZZ_WRITE_SEEDS=<folder> makes the target write its seeds there and exit.
#include "fuzz_file.hpp"
#include "ground.hpp"
#include "localizer_common.hpp"
#include "pyramid_cache.hpp"

#include <tether/log.hpp>

namespace {

const std::string kKey = "tether-global-cache/fuzz\n";

template <int D>
tether::bnb::Grid<D> seed_grid(int n) {
  std::vector<tether::bnb::Index<D>> occupied;
  for (int i = 0; i < n; ++i) {
    tether::bnb::Index<D> c{};
    for (int a = 0; a < D; ++a) c[a] = (i * (a + 3)) % 7 - 3;
    occupied.push_back(c);
  }
  return tether::global::make_score_grid<D>(occupied, 0.5, 0.5);
}

template <int D>
std::uint64_t read_all(const tether::bnb::Pyramid<D>& pyramid) {
  std::uint64_t sum = 0;
  for (const tether::bnb::Grid<D>& g : pyramid.levels) {
    if (g.values.size() != g.count()) std::abort();
    tether::bnb::Index<D> i = g.min;
    // The corners and one cell past them, as a search near the grid's edge reads them.
    for (int corner = 0; corner < (1 << D); ++corner) {
      for (int a = 0; a < D; ++a) i[a] = (corner >> a & 1) ? g.min[a] + g.size[a] : g.min[a] - 1;
      sum += g.at(i);
      for (int a = 0; a < D; ++a) i[a] = (corner >> a & 1) ? g.min[a] + g.size[a] - 1 : g.min[a];
      sum += g.at(i);
    }
    for (std::uint8_t v : g.values) sum += v;
  }
  return sum;
}

}  // namespace

namespace bnb = tether::bnb;

extern "C" int LLVMFuzzerInitialize(int*, char***) {
  const char* seeds = std::getenv("TETHER_FUZZ_WRITE_SEEDS");
  if (seeds == nullptr) return 0;
  const std::string dir = seeds;
  {
    std::vector<Eigen::Vector3f> ground;
    for (int i = 0; i < 200; ++i) ground.emplace_back(0.2f * (i % 20), 0.2f * (i / 20), 0.01f * (i % 7));
    tether::global::GroundField::Settings settings;
    settings.cell = 0.5;
    const std::string extra = tether::global::GroundField::estimate(ground, settings).serialize();
    if (!tether::global::save_pyramid<2>(dir + "/bbs2d.tglobal", kKey, bnb::Pyramid<2>::build(seed_grid<2>(12), 3, 1), extra))
      std::abort();
  }
  if (!tether::global::save_pyramid<3>(dir + "/bbs4d.tglobal", kKey, bnb::Pyramid<3>::build(seed_grid<3>(12), 2, 1)))
    std::abort();
  std::exit(0);
}

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static const bool quiet = [] {
    spdlog::set_level(spdlog::level::off);
    return true;
  }();
  (void)quiet;
  if (size < 1) return 0;
  const std::string path = tether::fuzz::as_file(data + 1, size - 1, ".tglobal");
  std::string extra;
  if (data[0] % 2 == 0) {
    bnb::Pyramid<2> pyramid;
    if (!tether::global::load_pyramid<2>(path, kKey, pyramid, &extra)) return 0;
    (void)read_all(pyramid);
    tether::global::GroundField field;
    if (field.deserialize(extra)) (void)field.height(0.3f, -0.7f);
  } else {
    bnb::Pyramid<3> pyramid;
    if (!tether::global::load_pyramid<3>(path, kKey, pyramid, &extra)) return 0;
    (void)read_all(pyramid);
  }
  return 0;
}
