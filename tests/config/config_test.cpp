// The config node: typed access, locations, overrides, defaults.
#include <tether/config.hpp>
#include <tether/params.hpp>

#include <gtest/gtest.h>

namespace tether {
namespace {

TEST(Config, TypedAccessWithLocations) {
  const Config c = Config::parse("a:\n  b: 1.5\n  n: 3\n  flag: yes\n  list: [1, 2, 3]\n  name: hello\n", "inline.yaml");
  EXPECT_DOUBLE_EQ(c["a"].get<double>("b"), 1.5);
  EXPECT_EQ(c["a"].get<int>("n"), 3);
  EXPECT_TRUE(c["a"].get<bool>("flag"));
  EXPECT_EQ(c["a"].get<std::vector<double>>("list"), (std::vector<double>{1, 2, 3}));
  EXPECT_EQ(c["a"].get<std::string>("name"), "hello");
  EXPECT_EQ(c["a"].get_or<double>("missing", 7.0), 7.0);
  const SourceLocation where = c["a"]["b"].location();
  EXPECT_EQ(where.file, "inline.yaml");
  EXPECT_EQ(where.line, 2);
  EXPECT_EQ(where.path, "a.b");
  EXPECT_EQ(c["a"]["list"][2].location().path, "a.list[2]");
}

TEST(Config, WrongTypeAndMissingKeyThrowWithThePath) {
  const Config c = Config::parse("a:\n  b: abc\n", "x.yaml");
  try {
    c["a"].get<double>("b");
    FAIL() << "expected a ConfigError";
  } catch (const ConfigError& e) {
    EXPECT_STREQ(e.what(), "x.yaml:2: a.b: expected a number, got 'abc'");
  }
  try {
    c["a"].get<int>("missing");
    FAIL() << "expected a ConfigError";
  } catch (const ConfigError& e) {
    EXPECT_EQ(e.where().path, "a.missing");
    EXPECT_EQ(e.reason(), "missing required key");
  }
  // get_or still rejects a present value of the wrong type.
  EXPECT_THROW(c["a"].get_or<double>("b", 1.0), ConfigError);
}

TEST(Config, MalformedYamlNamesFileAndLine) {
  try {
    Config::parse("a: [1, 2\nb: 3\n", "bad.yaml");
    FAIL();
  } catch (const ConfigError& e) {
    EXPECT_EQ(e.where().file, "bad.yaml");
    EXPECT_GT(e.where().line, 0);
    EXPECT_NE(e.reason().find("malformed YAML"), std::string::npos);
  }
}

TEST(Config, UnreadableFileIsAConfigError) { EXPECT_THROW(Config::load_file("/no/such/pipeline.yaml"), ConfigError); }

TEST(Config, SetOverridesNestedKeysAndListElements) {
  Config c = Config::parse("a:\n  b: 1\nlist:\n  - { x: 1 }\n  - { x: 2 }\n", "x.yaml");
  c.set("a.b", "5");
  c.set("a.c.d", "[1, 2]");
  c.set("list.1.x", "9");
  c.set("list[0].x", "8");
  EXPECT_EQ(c["a"].get<int>("b"), 5);
  EXPECT_EQ(c["a"]["c"].get<std::vector<double>>("d"), (std::vector<double>{1, 2}));
  EXPECT_EQ(c["list"][1].get<int>("x"), 9);
  EXPECT_EQ(c["list"][0].get<int>("x"), 8);
  EXPECT_EQ(c["a"]["b"].location().file, "<command line>");
  EXPECT_EQ(c["a"]["c"].location().file, "<command line>");
  EXPECT_EQ(c["list"].location().file, "x.yaml");  // untouched parents keep their file location
  EXPECT_THROW(c.set("list.7.x", "1"), ConfigError);
  EXPECT_THROW(c.set("a.b.z", "1"), ConfigError);  // goes through a scalar
  EXPECT_THROW(c.set("a.b", "[unclosed"), ConfigError);
}

TEST(Config, ResolvesRelativePathsAgainstTheFile) {
  const std::string path = std::string(TETHER_TEST_DATA_DIR) + "/config/valid.yaml";
  const Config c = Config::load_file(path);
  EXPECT_EQ(c.base_dir(), std::string(TETHER_TEST_DATA_DIR) + "/config");
  EXPECT_EQ(c.resolve_path("/abs/x"), "/abs/x");
  EXPECT_EQ(c.resolve_path("map.pcd"), std::string(TETHER_TEST_DATA_DIR) + "/config/map.pcd");
}

ParamTable sample_table() {
  ParamTable t;
  t.add_double("leaf", 0.25, "m", "voxel size").range(0.001, 10.0);
  t.add_int("k", 10, "", "neighbours").at_least(3);
  t.add_enum("mode", "fast", {"fast", "exact"}, "how");
  t.add_string("label", "a:b", "a string default that looks like YAML");
  t.add_double("imu.acc_noise", 0.05, "m/s^2/sqrt(Hz)", "accelerometer noise density").at_least(0.0);
  t.add_input_path("map", "", "a map").required();
  t.add_double_list("origin", {0, 0, 0}, "m", "origin").size(3);
  return t;
}

std::vector<Diagnostic> check(const std::string& yaml) {
  std::vector<Diagnostic> out;
  validate(Config::parse(yaml, "t.yaml"), sample_table(), ValidationOptions{{"module"}, false}, out);
  return out;
}

TEST(Params, ValidConfigHasNoProblems) {
  EXPECT_TRUE(check("module: x\nleaf: 0.5\nk: 5\nmode: exact\nimu: { acc_noise: 0.1 }\nmap: m.pcd\norigin: [1, 2, 3]\n").empty());
}

TEST(Params, EveryKindOfProblemIsReported) {
  const auto problems = check("leef: 0.5\nk: 2\nmode: fats\nimu: { acc_nois: 1 }\norigin: [1, 2]\nleaf: x\n");
  std::vector<std::string> texts;
  for (const auto& d : problems) texts.push_back(d.to_string());
  ASSERT_EQ(texts.size(), 7u) << ::testing::PrintToString(texts);
  EXPECT_EQ(texts[0], "t.yaml:1: leef: unknown key 'leef' (did you mean 'leaf'?)");
  EXPECT_EQ(texts[1], "t.yaml:2: k: must be >= 3, got 2");
  EXPECT_EQ(texts[2], "t.yaml:3: mode: 'fats' is not one of: fast, exact (did you mean 'fast'?)");
  EXPECT_EQ(texts[3], "t.yaml:4: imu.acc_nois: unknown key 'acc_nois' (did you mean 'acc_noise'?)");
  EXPECT_EQ(texts[4], "t.yaml:5: origin: expected 3 numbers, got 2");
  EXPECT_EQ(texts[5], "t.yaml:6: leaf: expected a number, got 'x'");
  EXPECT_NE(texts[6].find("map: missing required key"), std::string::npos) << texts[6];
}

TEST(Params, DefaultsAreFilledInAndStringsStayStrings) {
  const Config c = with_defaults(Config::parse("leaf: 0.5\n", "t.yaml"), sample_table());
  EXPECT_DOUBLE_EQ(c.get<double>("leaf"), 0.5);
  EXPECT_EQ(c.get<int>("k"), 10);
  EXPECT_EQ(c.get<std::string>("label"), "a:b");
  EXPECT_DOUBLE_EQ(c["imu"].get<double>("acc_noise"), 0.05);
  EXPECT_EQ(c.get<std::vector<double>>("origin"), (std::vector<double>{0, 0, 0}));
  EXPECT_FALSE(c.has("map"));  // required: no default
  EXPECT_EQ(c["k"].location().file, "<default>");
}

TEST(Params, DidYouMean) {
  EXPECT_EQ(did_you_mean("voxelgrid", {"crop", "voxel_grid"}), std::optional<std::string>("voxel_grid"));
  EXPECT_EQ(did_you_mean("zzz", {"crop", "voxel_grid"}), std::nullopt);
}

TEST(Config, AssignmentsSplitAtTheFirstEquals) {
  EXPECT_EQ(parse_assignment("a.b=1"), std::make_optional(std::make_pair(std::string("a.b"), std::string("1"))));
  EXPECT_EQ(parse_assignment("sinks[0].path=a=b.tum"),
            std::make_optional(std::make_pair(std::string("sinks[0].path"), std::string("a=b.tum"))));
  EXPECT_EQ(parse_assignment("init.hint="), std::make_optional(std::make_pair(std::string("init.hint"), std::string())));
  EXPECT_EQ(parse_assignment("=1"), std::nullopt);
  EXPECT_EQ(parse_assignment("no_value"), std::nullopt);
}

}  // namespace
}  // namespace tether
