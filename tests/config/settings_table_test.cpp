// SettingsTable: one declaration per parameter fills the struct, with the struct's defaults; the
// pipeline's core sections read through it; one pose parser.
#include <tether/engine/pipeline.hpp>
#include <tether/engine/pipeline_settings.hpp>
#include <tether/pose_config.hpp>
#include <tether/settings_table.hpp>

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>

namespace tether {
namespace {

enum class Shape { kBox, kBall };

struct Demo {
  double leaf = 0.25;
  int k = 10;
  std::size_t budget = 5000;
  bool on = true;
  std::string name = "demo";
  std::vector<double> offset = {0, 0, 1};
  Shape shape = Shape::kBall;
  struct Inner {
    double gain = 2.0;
  } inner;
  std::string map;
};

SettingsTable<Demo> demo_table() {
  SettingsTable<Demo> t;
  t.add("leaf", "m", "voxel edge", &Demo::leaf).range(0.001, 100.0);
  t.add("k", "", "neighbours", &Demo::k).range(1, 64);
  t.add("budget", "", "points", &Demo::budget).at_least(1);
  t.add("on", "", "switch", &Demo::on);
  t.add("name", "", "a name", &Demo::name);
  t.add("offset", "m", "an offset", &Demo::offset).size(3);
  t.add_enum("shape", std::vector<std::pair<std::string, Shape>>{{"box", Shape::kBox}, {"ball", Shape::kBall}}, "a shape",
             &Demo::shape);
  t.add("inner.gain", "", "nested", &Demo::inner, &Demo::Inner::gain).range(0.0, 10.0);
  t.add_input_path("map", "a file", &Demo::map);
  return t;
}

TEST(SettingsTable, DeclaresTheStructsDefaultsWithTheRightTypes) {
  const SettingsTable<Demo> t = demo_table();
  const ParamTable& table = t.table();
  ASSERT_EQ(table.specs().size(), 9u);
  EXPECT_EQ(table.find("leaf")->default_value, "0.25");
  EXPECT_EQ(table.find("leaf")->type, ParamType::kDouble);
  EXPECT_EQ(table.find("leaf")->unit, "m");
  EXPECT_EQ(*table.find("leaf")->min, 0.001);
  EXPECT_EQ(table.find("k")->type, ParamType::kInt);
  EXPECT_EQ(table.find("budget")->default_value, "5000");
  EXPECT_EQ(table.find("on")->default_value, "true");
  EXPECT_EQ(table.find("name")->type, ParamType::kString);
  EXPECT_EQ(table.find("offset")->default_value, "[0, 0, 1]");
  EXPECT_EQ(table.find("offset")->list_size, 3);
  EXPECT_EQ(table.find("shape")->type, ParamType::kEnum);
  EXPECT_EQ(table.find("shape")->default_value, "ball");
  EXPECT_EQ(table.find("shape")->choices, (std::vector<std::string>{"box", "ball"}));
  EXPECT_EQ(table.find("inner.gain")->default_value, "2");
  EXPECT_EQ(table.find("map")->type, ParamType::kInputPath);
}

TEST(SettingsTable, ReadsEveryMemberFromTheNodeOrItsDefault) {
  const auto dir = std::filesystem::temp_directory_path() / "tether_settings_table";
  std::filesystem::create_directories(dir);
  std::ofstream(dir / "cloud.pcd") << "x";
  const auto file = dir / "p.yaml";
  std::ofstream(file) << "module: demo\nleaf: 0.5\nk: 3\nbudget: 70000\non: false\nname: other\noffset: [1, 2, 3]\n"
                         "shape: box\ninner:\n  gain: 4.5\nmap: cloud.pcd\n";
  const auto read = demo_table().read(Config::load_file(file.string()));
  ASSERT_TRUE(read) << read.status().message();
  const Demo& d = *read;
  EXPECT_EQ(d.leaf, 0.5);
  EXPECT_EQ(d.k, 3);
  EXPECT_EQ(d.budget, 70000u);
  EXPECT_FALSE(d.on);
  EXPECT_EQ(d.name, "other");
  EXPECT_EQ(d.offset, (std::vector<double>{1, 2, 3}));
  EXPECT_EQ(d.shape, Shape::kBox);
  EXPECT_EQ(d.inner.gain, 4.5);
  EXPECT_EQ(d.map, (dir / "cloud.pcd").string());  // resolved against the file's folder

  // Absent keys take the default, also over what the struct held before.
  Demo changed;
  changed.leaf = 9.0;
  changed.inner.gain = 9.0;
  ASSERT_TRUE(demo_table().read(Config::parse("k: 4\n"), changed));
  EXPECT_EQ(changed.k, 4);
  EXPECT_EQ(changed.leaf, 0.25);
  EXPECT_EQ(changed.inner.gain, 2.0);
  // No node at all: every default.
  const auto none = demo_table().read(Config()["absent"]);
  ASSERT_TRUE(none);
  EXPECT_EQ(none->name, "demo");
  std::filesystem::remove_all(dir);
}

TEST(SettingsTable, ProblemsNameTheFileLineAndKey) {
  const auto t = demo_table();
  const auto bad = t.read(Config::parse("leaf: -1\nshpe: box\ninner:\n  gain: abc\n", "demo.yaml"));
  ASSERT_FALSE(bad);
  const std::string m = bad.status().message();
  EXPECT_NE(m.find("demo.yaml:1: leaf: must be in [0.001, 100] m, got -1"), std::string::npos) << m;
  EXPECT_NE(m.find("demo.yaml:2: shpe: unknown key 'shpe' (did you mean 'shape'?)"), std::string::npos) << m;
  EXPECT_NE(m.find("demo.yaml:4: inner.gain: expected a number, got 'abc'"), std::string::npos) << m;
  // A value the member's type cannot hold is refused, not wrapped.
  struct Small {
    int n = 1;
  };
  SettingsTable<Small> small;
  small.add("n", "", "a count", &Small::n);
  const auto huge = small.read(Config::parse("n: 99999999999\n", "s.yaml"));
  ASSERT_FALSE(huge);
  EXPECT_NE(huge.status().message().find("s.yaml:1: n:"), std::string::npos) << huge.status().message();
  // Negative values fit a signed member (and its default may be one: sim's seed is -1).
  const auto negative = small.read(Config::parse("n: -3\n", "s.yaml"));
  ASSERT_TRUE(negative) << negative.status().message();
  EXPECT_EQ(negative->n, -3);
  struct Signed {
    long long seed = -1;
    std::size_t count = 2;
  };
  SettingsTable<Signed> sig;
  sig.add("seed", "", "a seed", &Signed::seed).at_least(-1);
  sig.add("count", "", "a count", &Signed::count);
  const auto with_default = sig.read(Config::parse("seed: -1\n", "s.yaml"));
  ASSERT_TRUE(with_default) << with_default.status().message();
  EXPECT_EQ(with_default->seed, -1);
  const auto below_zero = sig.read(Config::parse("count: -1\n", "s.yaml"));
  ASSERT_FALSE(below_zero);  // an unsigned member refuses a negative value
  EXPECT_NE(below_zero.status().message().find("s.yaml:1: count:"), std::string::npos) << below_zero.status().message();
  const auto enum_word = t.read(Config::parse("shape: cube\n", "e.yaml"));
  ASSERT_FALSE(enum_word);
  EXPECT_NE(enum_word.status().message().find("'cube' is not one of: box, ball"), std::string::npos);
  const auto missing = t.read(Config::parse("map: nowhere.pcd\n", "m.yaml"));
  ASSERT_FALSE(missing);
  EXPECT_NE(missing.status().message().find("no such file or folder"), std::string::npos);
}

TEST(SettingsTable, WordChoicesIntegerListsAndUnboundAnyParameters) {
  struct Mod {
    std::string box = "none";
    std::vector<int> columns = {0, 1, 2};
    std::string out = "out.txt";
  };
  SettingsTable<Mod> t;
  t.add_enum("box", {"none", "keep_inside", "remove_inside"}, "what to do with the box", &Mod::box);
  t.add("columns", "", "columns", &Mod::columns).size(3).at_least(0);
  t.add_any("scenario", "anything").required();
  t.add_output_path_as_written("out", "a file the module places", &Mod::out);
  const ParamTable& table = t.table();
  ASSERT_EQ(table.specs().size(), 4u);
  EXPECT_EQ(table.find("out")->type, ParamType::kOutputPath);
  EXPECT_EQ(table.find("out")->default_value, "out.txt");
  EXPECT_EQ(table.find("box")->type, ParamType::kEnum);
  EXPECT_EQ(table.find("box")->default_value, "none");
  EXPECT_EQ(table.find("box")->choices, (std::vector<std::string>{"none", "keep_inside", "remove_inside"}));
  EXPECT_EQ(table.find("columns")->type, ParamType::kDoubleList);
  EXPECT_EQ(table.find("columns")->default_value, "[0, 1, 2]");
  EXPECT_EQ(table.find("scenario")->type, ParamType::kAny);
  EXPECT_TRUE(table.find("scenario")->required);

  const auto dir = std::filesystem::temp_directory_path() / "tether_settings_table_words";
  std::filesystem::create_directories(dir);
  std::ofstream(dir / "w.yaml") << "box: keep_inside\ncolumns: [4, 5, 6]\nscenario: {a: 1}\nout: sub/o.txt\n";
  const auto read = t.read(Config::load_file((dir / "w.yaml").string()));
  std::filesystem::remove_all(dir);
  ASSERT_TRUE(read) << read.status().message();
  EXPECT_EQ(read->box, "keep_inside");
  EXPECT_EQ(read->columns, (std::vector<int>{4, 5, 6}));
  EXPECT_EQ(read->out, "sub/o.txt");  // kept as written, not resolved against the file's folder
  const auto defaults = t.read(Config::parse("scenario: x\n", "w.yaml"));
  ASSERT_TRUE(defaults) << defaults.status().message();
  EXPECT_EQ(defaults->box, "none");
  EXPECT_EQ(defaults->columns, (std::vector<int>{0, 1, 2}));
  EXPECT_EQ(defaults->out, "out.txt");

  const auto bad = t.read(Config::parse("box: sphere\n", "w.yaml"));
  ASSERT_FALSE(bad);
  EXPECT_NE(bad.status().message().find("w.yaml:1: box: 'sphere' is not one of"), std::string::npos)
      << bad.status().message();
  EXPECT_NE(bad.status().message().find("scenario"), std::string::npos) << bad.status().message();  // required
  const auto fraction = t.read(Config::parse("columns: [0, 1.5, 2]\nscenario: x\n", "w.yaml"));
  ASSERT_FALSE(fraction);
  EXPECT_NE(fraction.status().message().find("w.yaml:1"), std::string::npos) << fraction.status().message();
}

TEST(PipelineSettings, TheCoreSectionsFillTheirMembersAndKeepTheStructsDefaults) {
  const auto empty = read_pipeline_settings(Config::parse("source: {module: sim}\n"));
  ASSERT_TRUE(empty) << empty.status().message();
  const EstimatorSettings e;
  EXPECT_EQ(empty->estimator.mode, EstimatorMode::kTight);
  EXPECT_EQ(empty->estimator.window, e.window);
  EXPECT_EQ(empty->estimator.imu.gyro_noise, e.imu.gyro_noise);
  EXPECT_EQ(empty->estimator.registration.weight, e.registration.weight);
  EXPECT_EQ(empty->estimator.init_gyro_bias_sigma, e.init_gyro_bias_sigma);
  EXPECT_EQ(empty->global.gravity.window, GlobalInitSettings{}.gravity.window);
  EXPECT_EQ(empty->global.max_scan_points, GlobalInitSettings{}.max_scan_points);
  EXPECT_TRUE(empty->init.relocalize);
  EXPECT_EQ(empty->init.relocalize_radius, 20.0);
  EXPECT_EQ(empty->live.scan_timeout, LiveSettings{}.scan_timeout);
  EXPECT_EQ(empty->run.threads, 2);
  EXPECT_EQ(empty->run.max_frames, -1);
  EXPECT_TRUE(empty->map.cache);

  const auto set = read_pipeline_settings(Config::parse(
      "estimator:\n  mode: odometry\n  imu: {gyro_noise: 0.01}\n  registration: {weight: 0.5}\n  footprint_cell: 2\n"
      "init:\n  gyro_bias_sigma: 0.001\n  gravity_window: 3\n  max_scan_points: 20000\n  relocalize: false\n"
      "live: {scan_timeout: 2}\nrun: {threads: 1, max_frames: 10}\nextrinsics: {T_imu_lidar: [0, 0, 0.1, 0, 0, 0]}\n"));
  ASSERT_TRUE(set) << set.status().message();
  EXPECT_EQ(set->estimator.mode, EstimatorMode::kOdometry);
  EXPECT_EQ(set->estimator.imu.gyro_noise, 0.01);
  EXPECT_EQ(set->estimator.imu.acc_noise, e.imu.acc_noise);
  EXPECT_EQ(set->estimator.registration.weight, 0.5);
  EXPECT_EQ(set->footprint_cell, 2.0);
  EXPECT_EQ(set->estimator.init_gyro_bias_sigma, 0.001);
  EXPECT_EQ(set->global.gravity.window, 3.0);
  EXPECT_EQ(set->global.max_scan_points, 20000u);
  EXPECT_FALSE(set->init.relocalize);
  EXPECT_EQ(set->live.scan_timeout, 2.0);
  EXPECT_EQ(set->run.threads, 1);
  EXPECT_EQ(set->run.max_frames, 10);
  EXPECT_EQ(set->T_imu_lidar.size(), 6u);

  // The tables `tether check` validates against are the ones that read.
  for (const PipelineSection& section : pipeline_sections()) {
    const auto* bound = core_section_table(section.key);
    if (section.shape != PipelineSection::Shape::kCoreParams) {
      EXPECT_EQ(bound, nullptr) << section.key;
      continue;
    }
    ASSERT_NE(bound, nullptr) << section.key;
    ASSERT_EQ(bound->table().specs().size(), section.params.specs().size()) << section.key;
    for (std::size_t i = 0; i < section.params.specs().size(); ++i) {
      EXPECT_EQ(bound->table().specs()[i].name, section.params.specs()[i].name);
      EXPECT_EQ(bound->table().specs()[i].default_value, section.params.specs()[i].default_value);
    }
  }
}

TEST(PoseFromConfig, BothFormsAndTheirErrors) {
  const Config c = Config::parse(
      "q: [1, 2, 3, 0, 0, 0.7071067811865476, 0.7071067811865476]\nrpy: [1, 2, 3, 0, 0, 1.5707963267948966]\n"
      "five: [1, 2, 3, 4, 5]\nlong: [0, 0, 0, 0, 0, 0, 2]\n",
      "poses.yaml");
  const Isometry3 a = pose_from_config(c["q"]);
  const Isometry3 b = pose_from_config(c["rpy"]);
  EXPECT_TRUE(a.isApprox(b, 1e-12));
  EXPECT_TRUE(a.translation().isApprox(Vector3(1, 2, 3)));
  EXPECT_NEAR((a.linear() * Vector3::UnitX() - Vector3::UnitY()).norm(), 0.0, 1e-12);  // yaw 90 degrees
  // Roll, pitch, yaw are applied as Rz(yaw) Ry(pitch) Rx(roll).
  const Isometry3 rpy = pose_from_numbers({0, 0, 0, 0.1, 0.2, 0.3}, SourceLocation{});
  const Eigen::Matrix3d expected = (Eigen::AngleAxisd(0.3, Vector3::UnitZ()) * Eigen::AngleAxisd(0.2, Vector3::UnitY()) *
                                    Eigen::AngleAxisd(0.1, Vector3::UnitX()))
                                       .toRotationMatrix();
  EXPECT_TRUE(rpy.linear().isApprox(expected, 1e-12));
  try {
    pose_from_config(c["five"]);
    FAIL() << "five numbers are not a pose";
  } catch (const ConfigError& e) {
    EXPECT_EQ(std::string(e.what()),
              "poses.yaml:3: five: expected 6 ([x y z roll pitch yaw]) or 7 ([x y z qx qy qz qw]) numbers, got 5");
  }
  try {
    pose_from_config(c["long"]);
    FAIL() << "a quaternion of norm 2 is not a rotation";
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("poses.yaml:4: long: the quaternion [qx qy qz qw] is not unit length"),
              std::string::npos)
        << e.what();
  }
}

}  // namespace
}  // namespace tether
