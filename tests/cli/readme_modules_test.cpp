// The README's module table lists every in-tree module: each modules/<kind>/<name> and each
// plugins/<name> (a factor plugin) with a CMakeLists.txt, the templates aside.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>
#include <vector>

namespace {

namespace fs = std::filesystem;

const fs::path kSource = TETHER_SOURCE_DIR;

std::string readme() {
  std::ifstream in(kSource / "README.md");
  return std::string((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
}

/// "kind/name" of every in-tree module.
std::vector<std::pair<std::string, std::string>> in_tree_modules() {
  std::vector<std::pair<std::string, std::string>> modules;
  for (const char* kind : {"source", "preprocess", "registration", "global", "sink", "recorder"}) {
    for (const auto& dir : fs::directory_iterator(kSource / "modules" / kind)) {
      if (fs::exists(dir.path() / "CMakeLists.txt") && dir.path().filename() != "common") {
        modules.emplace_back(kind, dir.path().filename().string());
      }
    }
  }
  for (const auto& dir : fs::directory_iterator(kSource / "plugins")) {
    if (fs::exists(dir.path() / "CMakeLists.txt") && dir.path().filename() != "template") {
      modules.emplace_back("factor", dir.path().filename().string());
    }
  }
  return modules;
}

TEST(ReadmeModuleTable, ListsEveryInTreeModule) {
  const std::string text = readme();
  ASSERT_FALSE(text.empty()) << (kSource / "README.md");
  const auto modules = in_tree_modules();
  EXPECT_GE(modules.size(), 20u);  // the walk found the tree
  for (const auto& [kind, name] : modules) {
    const std::string row = "| " + kind + " | `" + name + "` |";
    EXPECT_NE(text.find(row), std::string::npos) << "README.md has no module-table row " << row;
  }
}

}  // namespace
