// The module host: finds module libraries on a search path, checks their ABI, and creates
// module objects whose lifetime keeps their library loaded.
#pragma once

#include <tether/module.hpp>
#include <tether/params.hpp>
#include <tether/status.hpp>

#include <exception>
#include <memory>
#include <string>
#include <vector>

namespace tether {

/// What a module library declares about itself.
struct ModuleInfo {
  std::string name;
  ModuleKind kind = ModuleKind::kSource;
  std::string version;
  std::string description;
  std::string path;  ///< the library file
  ParamTable params;
};

/// A library that could not be used, and why.
struct LoadProblem {
  std::string path;
  std::string reason;
};

class LoadedLibrary;

/// Finds and loads modules. Thread-compatible: use from one thread or synchronize.
class ModuleHost {
 public:
  /// Search path in order: $TETHER_MODULE_PATH (colon-separated), the module folder next to the
  /// running executable (build tree and installed layout alike), the install prefix.
  static std::vector<std::string> default_search_path();

  explicit ModuleHost(std::vector<std::string> search_path = default_search_path());
  ~ModuleHost();

  const std::vector<std::string>& search_path() const { return search_path_; }

  /// Every module found on the search path, first one wins for a (kind, name) pair. Libraries
  /// that are broken go to `problems` (if given) and are skipped.
  std::vector<ModuleInfo> discover(std::vector<LoadProblem>* problems = nullptr) const;

  /// Finds module `name` of `kind`. Errors say whether the name is unknown (with a did-you-mean)
  /// or exists with another kind.
  Result<ModuleInfo> find(ModuleKind kind, const std::string& name) const;

  /// Reads the descriptor of one library file, checking ABI and kind validity.
  Result<ModuleInfo> inspect(const std::string& library_path) const;

  /// Creates an object of `Interface` from module `name`. The object is not configured yet.
  template <typename Interface>
  Result<std::shared_ptr<Interface>> create(const std::string& name) const {
    auto object = create_raw(KindOf<Interface>::value, name, "");
    if (!object) return object.status();
    return std::shared_ptr<Interface>(*object, static_cast<Interface*>(object->get()));
  }

  /// Creates an object of `Interface` from a specific library file.
  template <typename Interface>
  Result<std::shared_ptr<Interface>> create_from_file(const std::string& path) const {
    auto object = create_raw(KindOf<Interface>::value, "", path);
    if (!object) return object.status();
    return std::shared_ptr<Interface>(*object, static_cast<Interface*>(object->get()));
  }

  /// Creates module `name` of `Interface` and configures it the way a pipeline configures a
  /// stage: `params` with the defaults of the module's parameter table filled in, and `context`
  /// (an empty instance name becomes `name`). An exception from configure() is an error too;
  /// configuration errors start with "<kind> '<instance name>': ".
  template <typename Interface>
  Result<std::shared_ptr<Interface>> create_configured(const std::string& name, const Config& params,
                                                       ModuleContext context = {}) const {
    auto info = find(KindOf<Interface>::value, name);
    if (!info) return info.status();
    auto object = create_from_file<Interface>(info->path);
    if (!object) return object.status();
    if (context.instance_name.empty()) context.instance_name = name;
    Status status;
    try {
      status = (*object)->configure(with_defaults(params, info->params), context);
    } catch (const std::exception& e) {
      status = Status::error(Status::Code::kInvalidArgument, e.what());
    }
    if (!status) {
      return Status::error(status.code(), std::string(to_string(KindOf<Interface>::value)) + " '" + context.instance_name +
                                              "': " + status.message());
    }
    return object;
  }

 private:
  // The object as returned by the library (a pointer to the kind's interface); its deleter calls
  // the library's destroy() and holds the library loaded.
  Result<std::shared_ptr<void>> create_raw(ModuleKind kind, const std::string& name, const std::string& path) const;
  Result<std::shared_ptr<LoadedLibrary>> open(const std::string& path) const;

  std::vector<std::string> search_path_;
};

}  // namespace tether
