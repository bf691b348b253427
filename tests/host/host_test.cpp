// The module host against one good and several deliberately broken libraries.
#include <tether/engine/host.hpp>
#include <tether/preprocessor.hpp>
#include <tether/sink.hpp>
#include <tether/source.hpp>

#include <dlfcn.h>
#include <gtest/gtest.h>

#include <string>

namespace tether {
namespace {

const std::string kDir = TETHER_TEST_MODULE_DIR;

std::string lib(const std::string& name) { return kDir + "/libtether_preprocess_" + name + ".so"; }

ModuleHost test_host() { return ModuleHost({kDir}); }

// The error must name the file and say why, in one message.
void expect_error(const Status& status, const std::string& file, const std::string& reason) {
  ASSERT_FALSE(status.is_ok());
  EXPECT_NE(status.message().find(file), std::string::npos) << status.message();
  EXPECT_NE(status.message().find(reason), std::string::npos) << status.message();
}

TEST(Host, LoadsAGoodModuleAndReadsItsDescriptor) {
  auto info = test_host().inspect(lib("counting"));
  ASSERT_TRUE(info) << info.status().message();
  EXPECT_EQ(info->name, "counting");
  EXPECT_EQ(info->kind, ModuleKind::kPreprocess);
  EXPECT_EQ(info->version, "1.2.3");
  ASSERT_EQ(info->params.specs().size(), 1u);
  EXPECT_EQ(info->params.specs()[0].name, "scale");
}

TEST(Host, FindsModulesByKindAndName) {
  ModuleHost host = test_host();
  auto found = host.find(ModuleKind::kPreprocess, "counting");
  ASSERT_TRUE(found) << found.status().message();
  EXPECT_EQ(found->path, lib("counting"));

  auto typo = host.find(ModuleKind::kPreprocess, "countin");
  ASSERT_FALSE(typo);
  EXPECT_NE(typo.status().message().find("did you mean 'counting'"), std::string::npos) << typo.status().message();

  auto wrong_kind = host.find(ModuleKind::kSource, "counting");
  ASSERT_FALSE(wrong_kind);
  EXPECT_NE(wrong_kind.status().message().find("is a preprocess module, not a source module"), std::string::npos)
      << wrong_kind.status().message();
}

TEST(Host, RejectsAWrongAbiVersionBeforeAnythingElse) {
  auto info = test_host().inspect(lib("bad_abi"));
  expect_error(info.status(), lib("bad_abi"), "built for module ABI 99");
  EXPECT_EQ(info.status().code(), Status::Code::kAbiMismatch);
}

// The shared types hold fixed-size Eigen objects, whose layout is the Eigen version's and the
// static alignment's: a module built with another Eigen must be refused, saying both.
TEST(Host, RejectsAModuleBuiltWithAnotherEigen) {
  const Status version = test_host().inspect(lib("bad_eigen_version")).status();
  expect_error(version, lib("bad_eigen_version"), "built with Eigen 3.2.10 (static alignment");
  EXPECT_NE(version.message().find("this tether uses Eigen " + std::to_string(EIGEN_WORLD_VERSION) + "." +
                                   std::to_string(EIGEN_MAJOR_VERSION) + "." + std::to_string(EIGEN_MINOR_VERSION)),
            std::string::npos)
      << version.message();
  EXPECT_EQ(version.code(), Status::Code::kAbiMismatch);

  const Status align = test_host().inspect(lib("bad_eigen_align")).status();
  const std::string other = EIGEN_MAX_STATIC_ALIGN_BYTES == 32 ? "16" : "32";
  expect_error(align, lib("bad_eigen_align"), "(static alignment " + other + " bytes), this tether uses");
  EXPECT_NE(align.message().find("rebuild the module with the same Eigen"), std::string::npos) << align.message();
  EXPECT_EQ(align.code(), Status::Code::kAbiMismatch);
}

TEST(Host, RejectsAnUnknownKind) {
  expect_error(test_host().inspect(lib("bad_kind")).status(), lib("bad_kind"), "unknown module kind 42");
}

TEST(Host, RejectsALibraryWithoutEntryPoint) {
  expect_error(test_host().inspect(lib("no_entry")).status(), lib("no_entry"), "does not export tether_module_entry");
}

TEST(Host, RejectsAFileThatIsNotASharedLibrary) {
  expect_error(test_host().inspect(lib("text")).status(), lib("text"), "cannot load the library");
  expect_error(test_host().inspect(lib("empty")).status(), lib("empty"), "cannot load the library");
}

TEST(Host, RejectsALibraryWithAnUnresolvedSymbol) {
  const Status status = test_host().inspect(lib("unresolved")).status();
  expect_error(status, lib("unresolved"), "undefined symbol");
  EXPECT_NE(status.message().find("tether_test_function_that_does_not_exist"), std::string::npos) << status.message();
}

TEST(Host, AThrowingConstructorBecomesAnError) {
  auto object = test_host().create_from_file<Preprocessor>(lib("throwing"));
  expect_error(object.status(), lib("throwing"), "cannot open /dev/imaginary");
}

TEST(Host, RefusesToCreateTheWrongKind) {
  auto object = test_host().create_from_file<Sink>(lib("counting"));
  expect_error(object.status(), lib("counting"), "is a preprocess module");
}

TEST(Host, MissingFileIsNotFound) {
  auto info = test_host().inspect(kDir + "/libtether_preprocess_nothing.so");
  EXPECT_EQ(info.status().code(), Status::Code::kNotFound);
}

TEST(Host, DiscoverListsGoodModulesAndReportsEveryBrokenOne) {
  std::vector<LoadProblem> problems;
  std::vector<ModuleInfo> modules = test_host().discover(&problems);
  ASSERT_EQ(modules.size(), 2u);   // counting, and throwing (whose descriptor is fine; only create() throws)
  // bad_abi, bad_eigen_version, bad_eigen_align, bad_kind, no_entry, text, empty, unresolved
  EXPECT_EQ(problems.size(), 8u);
  for (const LoadProblem& p : problems) EXPECT_FALSE(p.reason.empty()) << p.path;
}

int live_objects(void* handle) {
  auto counter = reinterpret_cast<int (*)()>(dlsym(handle, "tether_test_live_objects"));
  return counter ? counter() : -1;
}

TEST(Host, TheLibraryStaysLoadedWhileItsObjectsLiveAndDestroysThem) {
  std::shared_ptr<Preprocessor> object;
  {
    ModuleHost host = test_host();
    auto created = host.create<Preprocessor>("counting");
    ASSERT_TRUE(created) << created.status().message();
    object = *created;
  }  // the host is gone; the object must still work
  void* handle = dlopen(lib("counting").c_str(), RTLD_NOW | RTLD_NOLOAD);
  ASSERT_NE(handle, nullptr) << "the library was unloaded while an object from it lives";
  EXPECT_EQ(live_objects(handle), 1);
  ASSERT_TRUE(object->configure(Config::parse("scale: 2.0"), ModuleContext{}).is_ok());
  PointCloud cloud;
  cloud.points.emplace_back(1.0f, 2.0f, 3.0f);
  ASSERT_TRUE(object->process(cloud, PreprocessContext{}).is_ok());
  EXPECT_EQ(cloud.points[0], Eigen::Vector3f(2.0f, 4.0f, 6.0f));

  object.reset();  // destroyed by the library's own destroy()
  EXPECT_EQ(live_objects(handle), 0);
  dlclose(handle);
}

TEST(Host, DefaultSearchPathHonoursTheEnvironment) {
  setenv("TETHER_MODULE_PATH", "/tmp/a:/tmp/b", 1);
  const std::vector<std::string> path = ModuleHost::default_search_path();
  unsetenv("TETHER_MODULE_PATH");
  ASSERT_GE(path.size(), 3u);
  EXPECT_EQ(path[0], "/tmp/a");
  EXPECT_EQ(path[1], "/tmp/b");
}

TEST(Host, FindsTheInTreeModulesNextToTheBinary) {
  ModuleHost host;
  for (const auto& [kind, name] : std::vector<std::pair<ModuleKind, std::string>>{{ModuleKind::kSource, "dataset"},
                                                                                  {ModuleKind::kPreprocess, "crop"},
                                                                                  {ModuleKind::kPreprocess, "voxel_grid"},
                                                                                  {ModuleKind::kSink, "trajectory"}}) {
    auto info = host.find(kind, name);
    EXPECT_TRUE(info) << name << ": " << info.status().message();
  }
}

}  // namespace
}  // namespace tether
