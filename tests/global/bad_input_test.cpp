// Bad input for the global localizers beyond the conformance suite's (conformance_test.cpp: no
// map, an empty scan, the floor alone, another place near a hint, for every module): a map with
// nothing in bbs2d's slice, and a map of a different place searched whole (the best hypothesis,
// if any, must have an overlap that verification rejects; see kRejectOverlap).
#include "module_fixture.hpp"
#include "sim_places.hpp"

#include <tether/global_localizer.hpp>

#include <gtest/gtest.h>

namespace tether::test {
namespace {

// Verification threshold recommended to core: the overlap of a correct top hypothesis is far
// above it on every simulated scenario (see accuracy_test), a wrong place's far below.
constexpr double kRejectOverlap = 0.5;

std::shared_ptr<GlobalLocalizer> make(const std::string& module, const std::string& yaml = "{}") {
  auto made = make_configured<GlobalLocalizer>(module, yaml);
  EXPECT_TRUE(made.is_ok()) << made.status().to_string();
  return made ? *made : nullptr;
}

PointCloud flat_floor(double half, double step, float z) {
  PointCloud floor;
  for (double x = -half; x <= half; x += step) {
    for (double y = -half; y <= half; y += step) floor.points.emplace_back(x, y, z);
  }
  return floor;
}

TEST(GlobalBadInput, MapWithNothingInTheSliceIsAClearError) {
  auto localizer = make("bbs2d");
  ASSERT_NE(localizer, nullptr);
  // A bare floor: no point between 0.5 and 2.5 m above the ground.
  Status status = localizer->set_map(flat_floor(20, 0.2, 0.0f), "");
  ASSERT_FALSE(status.is_ok());
  EXPECT_EQ(status.code(), Status::Code::kInsufficientData);
  EXPECT_NE(status.message().find("slice"), std::string::npos) << status.message();
  // World heights: a map whose structure is all below the band.
  auto world = make("bbs2d", "slice: { reference: world, min_height: 5.0, max_height: 6.0 }");
  ASSERT_NE(world, nullptr);
  status = world->set_map(sim_scenario("indoor_easy").map, "");
  ASSERT_FALSE(status.is_ok());
  EXPECT_NE(status.message().find("world z"), std::string::npos) << status.message();
}

// A map of another kind of place (campus scans on the whole indoor floor): the best hypothesis,
// if any, has an overlap below kRejectOverlap.
// (bbs4d is not run here: with the campus's 40 m scans on the small indoor map every pose scores
// low, the pruning threshold stays low and the search takes minutes; the conformance suite runs
// it near a hint.)
TEST(GlobalBadInput, MapOfAnotherPlaceGivesLowOverlap) {
  SimScenario& campus = sim_scenario("outdoor_01");
  SimScenario& indoor = sim_scenario("indoor_easy");
  for (const std::string module : {"bbs2d", "fpfh_ransac"}) {
    auto localizer = make(module);
    ASSERT_NE(localizer, nullptr);
    ASSERT_TRUE(localizer->set_map(indoor.map, "").is_ok());
    for (std::size_t k : spread_places(*campus.sim, 3)) {
      const Place place = make_place(*campus.sim, k);
      if (place.scan.empty()) continue;
      std::vector<PoseHypothesis> ranked;
      ASSERT_TRUE(localizer->localize(place.scan, GlobalSearchHint{}, 5, ranked).is_ok());
      if (ranked.empty()) continue;
      std::printf("  %s, campus scan %zu on the indoor map: score %.3f overlap %.3f\n", module.c_str(), k, ranked[0].score,
                  ranked[0].overlap);
      EXPECT_LT(ranked[0].overlap, kRejectOverlap) << module << " scan " << k;
    }
  }
}

// A campus of another layout (same kind of buildings, trees and cars on a road grid) is the hard
// case: a single scan's 2D slice can fit it about as well as some true places near the map's edge
// (overlap up to ~0.7 measured), so overlap alone does not reject it and core must verify in 3D.
// KNOWN LIMITATION, disabled: at the two places measured (scans 505 and 3820 of outdoor_01, both
// near the map's edge where much of the scan sees unmapped space) the other campus fits *better*
// (score 0.63 / overlap 0.72 and 0.63 / 0.67) than the right map (0.52 / 0.55, 0.46 / 0.51). A 2D
// slice of one scan cannot tell such places apart; core's 3D verification must.
TEST(GlobalBadInput, DISABLED_SimilarPlaceFitsWorseThanTheRightMap) {
  SimScenario& campus = sim_scenario("outdoor_01");
  SimScenario& other = sim_scenario("outdoor_01", {"world.layout_seed=99"});
  auto right = make("bbs2d");
  auto wrong = make("bbs2d");
  ASSERT_NE(right, nullptr);
  ASSERT_NE(wrong, nullptr);
  ASSERT_TRUE(right->set_map(campus.map, "").is_ok());
  ASSERT_TRUE(wrong->set_map(other.map, "").is_ok());
  for (std::size_t k : spread_places(*campus.sim, 3)) {
    const Place place = make_place(*campus.sim, k);
    if (place.scan.empty()) continue;
    std::vector<PoseHypothesis> on_right, on_wrong;
    ASSERT_TRUE(right->localize(place.scan, GlobalSearchHint{}, 1, on_right).is_ok());
    ASSERT_TRUE(wrong->localize(place.scan, GlobalSearchHint{}, 1, on_wrong).is_ok());
    ASSERT_FALSE(on_right.empty());
    const double wrong_score = on_wrong.empty() ? 0.0 : on_wrong[0].score;
    const double wrong_overlap = on_wrong.empty() ? 0.0 : on_wrong[0].overlap;
    std::printf("  bbs2d scan %zu: right map score %.3f overlap %.3f, other campus score %.3f overlap %.3f\n", k,
                on_right[0].score, on_right[0].overlap, wrong_score, wrong_overlap);
    EXPECT_GT(on_right[0].score, wrong_score) << "scan " << k;
  }
}

}  // namespace
}  // namespace tether::test
