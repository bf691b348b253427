// `tether check` semantics on real pipeline files in tests/data/config.
#include <tether/engine/pipeline.hpp>

#include <gtest/gtest.h>

namespace tether {
namespace {

const std::string kDir = std::string(TETHER_TEST_DATA_DIR) + "/config/";

std::vector<Diagnostic> check_file(const std::string& name, const std::vector<std::string>& sets = {}) {
  std::vector<Diagnostic> problems;
  auto pipeline = load_pipeline(kDir + name, sets, problems);
  if (pipeline) {
    ModuleHost host;
    auto more = check_pipeline(*pipeline, host);
    problems.insert(problems.end(), more.begin(), more.end());
  }
  return problems;
}

// Exactly one problem, at `line` and `path`, whose message contains `text`.
void expect_one(const std::string& file, int line, const std::string& path, const std::string& text) {
  const auto problems = check_file(file);
  ASSERT_EQ(problems.size(), 1u) << file << ": " << ::testing::PrintToString([&] {
    std::vector<std::string> t;
    for (const auto& d : problems) t.push_back(d.to_string());
    return t;
  }());
  const Diagnostic& d = problems[0];
  EXPECT_EQ(d.where.file, kDir + file);
  EXPECT_EQ(d.where.line, line) << d.to_string();
  EXPECT_EQ(d.where.path, path) << d.to_string();
  EXPECT_NE(d.message.find(text), std::string::npos) << d.to_string();
}

TEST(PipelineCheck, ValidPipelinePasses) {
  const auto problems = check_file("valid.yaml");
  for (const auto& d : problems) ADD_FAILURE() << d.to_string();
}

TEST(PipelineCheck, MalformedYaml) { expect_one("malformed.yaml", 4, "", "malformed YAML"); }
TEST(PipelineCheck, UnknownModule) { expect_one("unknown_module.yaml", 2, "source.module", "did you mean 'dataset'?"); }
TEST(PipelineCheck, WrongKind) {
  expect_one("wrong_kind.yaml", 2, "source.module", "'crop' is a preprocess module, not a source module");
}
TEST(PipelineCheck, UnknownKey) { expect_one("unknown_key.yaml", 6, "preprocess[0].lef", "did you mean 'leaf'?"); }
TEST(PipelineCheck, WrongType) { expect_one("wrong_type.yaml", 6, "preprocess[0].leaf", "expected a number, got 'small'"); }
TEST(PipelineCheck, OutOfRange) {
  expect_one("out_of_range.yaml", 6, "preprocess[0].leaf", "must be in [0.001, 100] m, got -0.5");
}
TEST(PipelineCheck, MissingRequiredKey) { expect_one("missing_required.yaml", 2, "source.path", "missing required key"); }
TEST(PipelineCheck, MissingFile) { expect_one("missing_file.yaml", 3, "source.path", "no such file or folder"); }

TEST(PipelineCheck, ReportsEveryProblemAtOnce) {
  const auto problems = check_file("everything_wrong.yaml");
  std::vector<std::pair<int, std::string>> got;
  for (const auto& d : problems) got.emplace_back(d.where.line, d.where.path);
  const std::vector<std::pair<int, std::string>> expected = {{5, "source.acc_unit"},
                                                             {3, "source.path"},
                                                             {8, "preprocess[0].max_rang"},
                                                             {10, "preprocess[1].leaf"},
                                                             {12, "preprocess[2].leaf"},
                                                             {11, "preprocess[2]"},
                                                             {13, "preprocess[3].module"},
                                                             {14, "preprocess[4].module"},
                                                             {18, "sinks[0].fsync"},
                                                             {22, "map.path"},
                                                             {23, "sinkz"},
                                                             {20, "extrinsics.T_imu_lidar"}};
  EXPECT_EQ(got, expected);
}

TEST(PipelineCheck, OverridesAreCheckedAndNamedAsCommandLine) {
  const auto problems = check_file("valid.yaml", {"preprocess.2.leaf=abc", "source.bogus=1", "run.threads=0", "noequals"});
  ASSERT_EQ(problems.size(), 1u);  // a malformed --set stops before the check
  EXPECT_EQ(problems[0].where.file, "<command line>");

  const auto checked = check_file("valid.yaml", {"preprocess.2.leaf=abc", "source.bogus=1", "run.threads=0"});
  ASSERT_EQ(checked.size(), 3u);
  for (const auto& d : checked) EXPECT_EQ(d.where.file, "<command line>") << d.to_string();
}

}  // namespace
}  // namespace tether
