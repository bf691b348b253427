// Global localizers through the module host: the in-tree modules declare kind `global` and a
// documented parameter table; a global localizer compiled apart from the tree
// (external_module/map_centroid.cpp) loads from its own folder and runs.
#include "module_fixture.hpp"

#include <tether/global_localizer.hpp>
#include <tether/engine/host.hpp>
#include <tether/preprocessor.hpp>

#include <gtest/gtest.h>

namespace tether::test {
namespace {

TEST(GlobalHost, InTreeModulesAreGlobalWithDocumentedParameters) {
  ModuleHost host;
  for (const std::string name : {"bbs2d", "bbs4d"}) {
    auto info = host.find(ModuleKind::kGlobal, name);
    ASSERT_TRUE(info.is_ok()) << info.status().to_string();
    EXPECT_EQ(info->kind, ModuleKind::kGlobal);
    EXPECT_FALSE(info->params.empty());
    for (const ParamSpec& spec : info->params.specs()) EXPECT_FALSE(spec.doc.empty()) << name << "." << spec.name;
    ASSERT_NE(info->params.find("resolution"), nullptr);
    EXPECT_EQ(info->params.find("resolution")->unit, "m");
  }
}

TEST(GlobalHost, RejectsBadParameters) {
  auto bad_slice = make_configured<GlobalLocalizer>("bbs2d", "slice: { min_height: 2.0, max_height: 1.0 }");
  ASSERT_FALSE(bad_slice.is_ok());
  EXPECT_NE(bad_slice.status().message().find("max_height"), std::string::npos) << bad_slice.status().message();
  auto bad_window = make_configured<GlobalLocalizer>("bbs4d", "z_window: [1.0]");
  ASSERT_FALSE(bad_window.is_ok());
  EXPECT_NE(bad_window.status().message().find("z_window"), std::string::npos) << bad_window.status().message();
}

TEST(GlobalHost, ExternalModuleLoadsAndRuns) {
  ModuleHost host({TETHER_EXTERNAL_GLOBAL_DIR});
  auto info = host.find(ModuleKind::kGlobal, "map_centroid");
  ASSERT_TRUE(info.is_ok()) << info.status().to_string();
  EXPECT_EQ(info->version, "0.0.1");
  ASSERT_NE(info->params.find("yaw"), nullptr);

  // Asked for as another kind, it is refused by name and kind.
  auto wrong = host.create<Preprocessor>("map_centroid");
  EXPECT_FALSE(wrong.is_ok());

  auto localizer = host.create<GlobalLocalizer>("map_centroid");
  ASSERT_TRUE(localizer.is_ok()) << localizer.status().to_string();
  ModuleContext context;
  context.instance_name = "global";
  ASSERT_TRUE((*localizer)->configure(with_defaults(Config::parse("yaw: 0.5", "test.yaml"), info->params), context).is_ok());

  PointCloud map;
  map.points = {Eigen::Vector3f(0, 0, 0), Eigen::Vector3f(2, 4, 6)};
  ASSERT_TRUE((*localizer)->set_map(map, "").is_ok());
  PointCloud scan;
  std::vector<PoseHypothesis> ranked;
  EXPECT_FALSE((*localizer)->localize(scan, GlobalSearchHint{}, 3, ranked).is_ok());  // empty scan
  scan.points = {Eigen::Vector3f(1, 0, 0)};
  ASSERT_TRUE((*localizer)->localize(scan, GlobalSearchHint{}, 3, ranked).is_ok());
  ASSERT_EQ(ranked.size(), 1u);
  EXPECT_TRUE(ranked[0].T_world_imu.translation().isApprox(Vector3(1, 2, 3)));
  EXPECT_NEAR(std::atan2(ranked[0].T_world_imu.linear()(1, 0), ranked[0].T_world_imu.linear()(0, 0)), 0.5, 1e-12);
}

}  // namespace
}  // namespace tether::test
