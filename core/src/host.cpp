#include <tether/engine/host.hpp>
#include <tether/log.hpp>

#include <dlfcn.h>

#include <algorithm>
#include <cstdlib>
#include <filesystem>
#include <set>

#ifndef TETHER_MODULE_DIR_FROM_BIN
#define TETHER_MODULE_DIR_FROM_BIN "../lib/tether/modules"
#endif
#ifndef TETHER_INSTALL_MODULE_DIR
#define TETHER_INSTALL_MODULE_DIR "/usr/local/lib/tether/modules"
#endif
#ifndef TETHER_BUILD_MODULE_DIR
#define TETHER_BUILD_MODULE_DIR ""
#endif

namespace fs = std::filesystem;

namespace tether {

/// An open module library. Closed when the last object created from it (and the last handle) is gone.
class LoadedLibrary {
 public:
  LoadedLibrary(std::string path, void* handle, const tether_module_descriptor* descriptor)
      : path_(std::move(path)), handle_(handle), descriptor_(descriptor) {}
  ~LoadedLibrary() {
    if (handle_ != nullptr) dlclose(handle_);
  }
  LoadedLibrary(const LoadedLibrary&) = delete;
  LoadedLibrary& operator=(const LoadedLibrary&) = delete;

  const std::string& path() const { return path_; }
  const tether_module_descriptor& descriptor() const { return *descriptor_; }

 private:
  std::string path_;
  void* handle_;
  const tether_module_descriptor* descriptor_;
};

namespace {

constexpr const char* kLibraryPrefix = "libtether_";
constexpr const char* kLibrarySuffix = ".so";

std::string executable_dir() {
  std::error_code ec;
  const fs::path exe = fs::read_symlink("/proc/self/exe", ec);
  return ec ? std::string() : exe.parent_path().string();
}

bool is_module_file(const fs::path& path) {
  const std::string name = path.filename().string();
  return name.rfind(kLibraryPrefix, 0) == 0 && name.size() > 3 && name.compare(name.size() - 3, 3, kLibrarySuffix) == 0;
}

// "Eigen 3.4.0 (static alignment 16 bytes)".
std::string eigen_tag(std::uint32_t version, std::uint32_t align) {
  return "Eigen " + std::to_string(version / 10000) + "." + std::to_string(version / 100 % 100) + "." +
         std::to_string(version % 100) + " (static alignment " + std::to_string(align) + " bytes)";
}

Status load_error(const std::string& path, const std::string& reason) {
  return Status::error(Status::Code::kInvalidArgument, path + ": " + reason);
}

}  // namespace

std::vector<std::string> ModuleHost::default_search_path() {
  std::vector<std::string> dirs;
  if (const char* env = std::getenv("TETHER_MODULE_PATH")) {
    std::string value(env);
    std::size_t start = 0;
    while (start <= value.size()) {
      const std::size_t colon = value.find(':', start);
      const std::string dir = value.substr(start, colon == std::string::npos ? std::string::npos : colon - start);
      if (!dir.empty()) dirs.push_back(dir);
      if (colon == std::string::npos) break;
      start = colon + 1;
    }
  }
  const std::string exe_dir = executable_dir();
  if (!exe_dir.empty()) dirs.push_back((fs::path(exe_dir) / TETHER_MODULE_DIR_FROM_BIN).lexically_normal().string());
  dirs.push_back(TETHER_INSTALL_MODULE_DIR);
  if (std::string(TETHER_BUILD_MODULE_DIR).size() > 0) dirs.push_back(TETHER_BUILD_MODULE_DIR);

  // Keep the first occurrence of each folder.
  std::vector<std::string> unique;
  std::set<std::string> seen;
  for (const std::string& dir : dirs) {
    std::error_code ec;
    const fs::path canonical = fs::weakly_canonical(dir, ec);
    const std::string key = ec ? dir : canonical.string();
    if (seen.insert(key).second) unique.push_back(dir);
  }
  return unique;
}

ModuleHost::ModuleHost(std::vector<std::string> search_path) : search_path_(std::move(search_path)) {}
ModuleHost::~ModuleHost() = default;

Result<std::shared_ptr<LoadedLibrary>> ModuleHost::open(const std::string& path) const {
  std::error_code ec;
  if (!fs::exists(path, ec)) return Status::error(Status::Code::kNotFound, path + ": no such file");
  if (!fs::is_regular_file(path, ec)) return load_error(path, "not a regular file");

  dlerror();
  // RTLD_NODELETE: memory a module allocated (a point cloud in an event, an OpenMP pool, a
  // library's static state) may outlive the module's objects; its code must stay mapped.
  void* handle = dlopen(path.c_str(), RTLD_NOW | RTLD_LOCAL | RTLD_NODELETE);
  if (handle == nullptr) {
    const char* reason = dlerror();
    std::string text = reason ? reason : "unknown dlopen error";
    // dlerror repeats the path; keep only the reason.
    const std::string prefix = path + ": ";
    if (text.rfind(prefix, 0) == 0) text = text.substr(prefix.size());
    return load_error(path, "cannot load the library: " + text);
  }
  dlerror();
  void* symbol = dlsym(handle, "tether_module_entry");
  if (symbol == nullptr) {
    dlclose(handle);
    return load_error(path, "not a tether module: it does not export tether_module_entry");
  }
  const auto entry = reinterpret_cast<tether_module_entry_fn>(symbol);
  const tether_module_descriptor* descriptor = nullptr;
  try {
    descriptor = entry();
  } catch (...) {
    dlclose(handle);
    return load_error(path, "tether_module_entry threw an exception");
  }
  if (descriptor == nullptr) {
    dlclose(handle);
    return load_error(path, "tether_module_entry returned no descriptor");
  }
  // The ABI comes first: nothing else in the descriptor can be trusted before it matches.
  if (descriptor->abi_version != TETHER_ABI_VERSION) {
    const unsigned got = descriptor->abi_version;
    dlclose(handle);
    return Status::error(Status::Code::kAbiMismatch, path + ": built for module ABI " + std::to_string(got) +
                                                         ", this tether uses ABI " + std::to_string(TETHER_ABI_VERSION) +
                                                         "; rebuild the module against this SDK");
  }
  if (descriptor->cxx_abi == nullptr || std::string(descriptor->cxx_abi) != TETHER_CXX_ABI_TAG) {
    const std::string got = descriptor->cxx_abi ? descriptor->cxx_abi : "(none)";
    dlclose(handle);
    return Status::error(Status::Code::kAbiMismatch, path + ": built with C++ library ABI '" + got + "', this tether uses '" +
                                                         TETHER_CXX_ABI_TAG + "'; rebuild the module with the same toolchain");
  }
  if (descriptor->eigen_version != TETHER_EIGEN_VERSION || descriptor->eigen_max_align != TETHER_EIGEN_MAX_ALIGN) {
    const std::string got = eigen_tag(descriptor->eigen_version, descriptor->eigen_max_align);
    dlclose(handle);
    return Status::error(Status::Code::kAbiMismatch, path + ": built with " + got + ", this tether uses " +
                                                         eigen_tag(TETHER_EIGEN_VERSION, TETHER_EIGEN_MAX_ALIGN) +
                                                         "; rebuild the module with the same Eigen and SIMD flags");
  }
  if (!is_valid_kind(descriptor->kind)) {
    const unsigned got = descriptor->kind;
    dlclose(handle);
    return load_error(path, "declares unknown module kind " + std::to_string(got) +
                                " (valid: source, preprocess, registration, global, sink, factor)");
  }
  if (descriptor->name == nullptr || descriptor->name[0] == '\0' || descriptor->create == nullptr ||
      descriptor->destroy == nullptr || descriptor->describe == nullptr) {
    dlclose(handle);
    return load_error(path, "incomplete descriptor (a name and describe/create/destroy functions are required)");
  }
  return std::make_shared<LoadedLibrary>(path, handle, descriptor);
}

Result<ModuleInfo> ModuleHost::inspect(const std::string& library_path) const {
  auto library = open(library_path);
  if (!library) return library.status();
  const tether_module_descriptor& d = (*library)->descriptor();
  ModuleInfo info;
  info.name = d.name;
  info.kind = static_cast<ModuleKind>(d.kind);
  info.version = d.version ? d.version : "";
  info.description = d.description ? d.description : "";
  info.path = library_path;
  char error[1024] = {0};
  int rc = -1;
  try {
    rc = d.describe(&info.params, error, sizeof(error));
  } catch (...) {
    std::snprintf(error, sizeof(error), "describe() threw an exception");
  }
  if (rc != 0) return load_error(library_path, std::string("cannot read the parameter table: ") + error);
  return info;
}

std::vector<ModuleInfo> ModuleHost::discover(std::vector<LoadProblem>* problems) const {
  std::vector<ModuleInfo> found;
  std::set<std::pair<ModuleKind, std::string>> seen;
  for (const std::string& dir : search_path_) {
    std::error_code ec;
    if (!fs::is_directory(dir, ec)) continue;
    std::vector<fs::path> files;
    for (const auto& entry : fs::directory_iterator(dir, ec)) {
      if (is_module_file(entry.path())) files.push_back(entry.path());
    }
    std::sort(files.begin(), files.end());
    for (const fs::path& file : files) {
      auto info = inspect(file.string());
      if (!info) {
        if (problems) problems->push_back({file.string(), info.status().message()});
        continue;
      }
      if (seen.insert({info->kind, info->name}).second) found.push_back(std::move(*info));
    }
  }
  return found;
}

Result<ModuleInfo> ModuleHost::find(ModuleKind kind, const std::string& name) const {
  // Fast path: the conventional file name, without opening every library.
  const std::string file = std::string(kLibraryPrefix) + to_string(kind) + "_" + name + kLibrarySuffix;
  for (const std::string& dir : search_path_) {
    const fs::path candidate = fs::path(dir) / file;
    std::error_code ec;
    if (!fs::exists(candidate, ec)) continue;
    auto info = inspect(candidate.string());
    if (!info) return info.status();
    if (info->kind == kind && info->name == name) return info;
  }

  std::vector<ModuleInfo> all = discover();
  std::vector<std::string> same_kind;
  for (const ModuleInfo& info : all) {
    if (info.name == name && info.kind == kind) return info;
    if (info.kind == kind) same_kind.push_back(info.name);
  }
  for (const ModuleInfo& info : all) {
    if (info.name == name) {
      return Status::error(Status::Code::kInvalidArgument, "'" + name + "' is a " + to_string(info.kind) + " module, not a " +
                                                               to_string(kind) + " module (" + info.path + ")");
    }
  }
  std::string message = "unknown " + std::string(to_string(kind)) + " module '" + name + "'";
  if (auto hint = did_you_mean(name, same_kind)) message += " (did you mean '" + *hint + "'?)";
  if (!same_kind.empty()) {
    message += "; available:";
    for (const std::string& n : same_kind) message += " " + n;
  } else {
    message += "; no " + std::string(to_string(kind)) + " modules were found on the search path";
  }
  return Status::error(Status::Code::kNotFound, message);
}

Result<std::shared_ptr<void>> ModuleHost::create_raw(ModuleKind kind, const std::string& name, const std::string& path) const {
  std::string library_path = path;
  if (library_path.empty()) {
    auto info = find(kind, name);
    if (!info) return info.status();
    library_path = info->path;
  }
  auto library = open(library_path);
  if (!library) return library.status();
  const tether_module_descriptor& d = (*library)->descriptor();
  if (static_cast<ModuleKind>(d.kind) != kind) {
    return load_error(library_path, std::string("is a ") + to_string(static_cast<ModuleKind>(d.kind)) + " module ('" + d.name +
                                        "'), but a " + to_string(kind) + " module is needed here");
  }
  char error[1024] = {0};
  void* object = nullptr;
  try {
    object = d.create(error, sizeof(error));
  } catch (...) {
    std::snprintf(error, sizeof(error), "create() let an exception escape");
  }
  if (object == nullptr) {
    return load_error(library_path, std::string("module '") + d.name +
                                        "' failed to create an object: " + (error[0] ? error : "no reason given"));
  }
  std::shared_ptr<LoadedLibrary> keep = std::move(*library);
  // The library destroys what it created, and stays loaded until then.
  return std::shared_ptr<void>(object, [keep](void* p) { keep->descriptor().destroy(p); });
}

}  // namespace tether
