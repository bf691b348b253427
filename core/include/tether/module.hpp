// The module ABI: what a shared library exports so that the tether host can load it.
//
// A module is one shared library exporting exactly one C entry point, `tether_module_entry`,
// which returns a pointer to a static, plain descriptor. The host
//   1. dlopens the library (RTLD_NOW, so unresolved symbols fail at load, not later),
//   2. reads the descriptor and checks `abi_version`, `cxx_abi` and the Eigen tag before
//      anything else,
//   3. checks `kind` against the interface it needs,
//   4. asks for the parameter table (`describe`) and creates objects (`create`),
//   5. returns every object to the library's own `destroy`, and keeps the library loaded
//      while any object from it lives (libraries are opened with RTLD_NODELETE, so memory a
//      module handed out, such as the point cloud of an event, stays valid after its objects).
// No exception ever crosses these C functions: they catch and report through `error`.
//
// Module and host share C++ types (the interface classes below, std::string, Eigen), so a module
// must be compiled against the same tether SDK headers with a compatible C++ standard library
// and the same Eigen: `cxx_abi` records the library ABI it was built with, `eigen_version` and
// `eigen_max_align` the Eigen version and static alignment (which set the layout of fixed-size
// matrices in the shared types), and the host refuses a mismatch of any of them.
//
// A module compiles against the SDK only (target tether::sdk; factor plugins tether::factor_sdk,
// which adds Ceres): these headers under tether/, never tether/engine/.
//
// Writing a module:
//   class MyCrop : public tether::Preprocessor {
//    public:
//     static const tether::SettingsTable<MySettings>& settings_table();  // or: static ParamTable parameters();
//     tether::Status configure(const tether::Config& params, const tether::ModuleContext& ctx) override;
//     ...
//   };
//   TETHER_MODULE(tether::Preprocessor, MyCrop, "my_crop", "1.0.0", "crops points by range")
#pragma once

#include <tether/config.hpp>
#include <tether/params.hpp>
#include <tether/status.hpp>

#include <Eigen/Core>

#include <atomic>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <exception>
#include <string>
#include <type_traits>

/// Bumped whenever an interface class or the descriptor changes in a way that breaks modules.
/// ABI 4: TrackingStatus gained kNoScans (a sink built before it would not know the value it is
/// given); the descriptor records the Eigen version and static alignment (eigen_version,
/// eigen_max_align); modules link libtether_sdk, no longer libtether_core.
/// ABI 5: FrameOutput carries the frame's preprocessed cloud; Sink gained wants_map()/set_map().
/// ABI 6: DatasetWriter's members changed (its text files are LineFiles).
/// ABI 7: Scan carries its receipt time and the drops before it; FrameOutput gained
/// map_inlier_share, latency_ms and dropped_scans.
#define TETHER_ABI_VERSION 7u

#if defined(__GLIBCXX__)
#if _GLIBCXX_USE_CXX11_ABI
#define TETHER_CXX_ABI_TAG "libstdc++/cxx11"
#else
#define TETHER_CXX_ABI_TAG "libstdc++/cxx98"
#endif
#elif defined(_LIBCPP_VERSION)
#define TETHER_CXX_ABI_TAG "libc++"
#else
#define TETHER_CXX_ABI_TAG "unknown"
#endif

/// The Eigen a module is built with, as WORLD * 10000 + MAJOR * 100 + MINOR (3.4.0 is 30400).
#define TETHER_EIGEN_VERSION \
  (static_cast<std::uint32_t>(EIGEN_WORLD_VERSION) * 10000u + EIGEN_MAJOR_VERSION * 100u + EIGEN_MINOR_VERSION)
/// Eigen's alignment of fixed-size objects [bytes] (0: unaligned); it depends on the SIMD flags.
#define TETHER_EIGEN_MAX_ALIGN static_cast<std::uint32_t>(EIGEN_MAX_STATIC_ALIGN_BYTES)

#define TETHER_EXPORT __attribute__((visibility("default")))

extern "C" {

/// Module kinds; the numeric values are part of the ABI.
enum tether_module_kind : std::uint32_t {
  TETHER_KIND_SOURCE = 1,
  TETHER_KIND_PREPROCESS = 2,
  TETHER_KIND_REGISTRATION = 3,
  TETHER_KIND_GLOBAL = 4,
  TETHER_KIND_SINK = 5,
  TETHER_KIND_FACTOR = 6,
  TETHER_KIND_RECORDER = 7,
};

/// The descriptor a module library exports. All strings are static and NUL-terminated.
struct tether_module_descriptor {
  std::uint32_t abi_version;      ///< TETHER_ABI_VERSION the module was built with
  const char* cxx_abi;            ///< TETHER_CXX_ABI_TAG the module was built with
  std::uint32_t eigen_version;    ///< TETHER_EIGEN_VERSION the module was built with
  std::uint32_t eigen_max_align;  ///< TETHER_EIGEN_MAX_ALIGN the module was built with [bytes]
  std::uint32_t kind;             ///< a tether_module_kind
  const char* name;               ///< module name used in pipelines, e.g. "vgicp"
  const char* version;            ///< the module's own version, e.g. "1.2.0"
  const char* description;        ///< one line
  /// Writes the module's parameter table into `table` (a tether::ParamTable*). Returns 0 on
  /// success; otherwise writes a NUL-terminated reason into `error` (capacity `error_size`).
  int (*describe)(void* table, char* error, std::size_t error_size);
  /// Creates one object of the kind's interface and returns it as void* (a pointer to the
  /// interface type, e.g. tether::Source*). Returns null and writes the reason on failure.
  void* (*create)(char* error, std::size_t error_size);
  /// Destroys an object returned by `create` of this same library.
  void (*destroy)(void* object);
};

/// The one entry point of a module library.
typedef const tether_module_descriptor* (*tether_module_entry_fn)(void);
}

namespace tether {

enum class ModuleKind : std::uint32_t {
  kSource = TETHER_KIND_SOURCE,
  kPreprocess = TETHER_KIND_PREPROCESS,
  kRegistration = TETHER_KIND_REGISTRATION,
  kGlobal = TETHER_KIND_GLOBAL,
  kSink = TETHER_KIND_SINK,
  kFactor = TETHER_KIND_FACTOR,
  kRecorder = TETHER_KIND_RECORDER,
};

/// "source", "preprocess", "registration", "global", "sink", "factor", "recorder".
const char* to_string(ModuleKind kind);
/// Inverse of to_string; false for an unknown word.
bool parse_module_kind(const std::string& word, ModuleKind& kind);
/// True for a value that names a kind.
bool is_valid_kind(std::uint32_t kind);

/// What a module gets besides its parameters when it is configured.
struct ModuleContext {
  std::string instance_name;  ///< the instance's name in the pipeline ("crop", or the `name:` given)
  std::string base_dir;       ///< folder of the pipeline file; relative paths resolve against it
  std::string output_dir;     ///< the run's output folder (`tether run --out`), "" for `tether check`
  int num_threads = 1;        ///< threads the module may use for its own parallel work
  /// Set when the run is asked to stop (Ctrl-C, SIGTERM); null when nothing can stop it. A source
  /// that waits for live data checks it while it waits and ends its stream (kEndOfStream) within
  /// about 0.1 s of it being set. Valid for the module's lifetime.
  const std::atomic<bool>* stop = nullptr;
};

/// Base of every module object. Lifecycle: created by the host, configured exactly once, then
/// used; destroyed by the library that created it.
class Module {
 public:
  virtual ~Module() = default;

  /// Reads and validates the instance's parameters. `params` already holds every declared
  /// default, so modules read with Config::get. Returns an error naming the key path on invalid
  /// values; must not throw (the host treats an escaped exception as a configuration error).
  virtual Status configure(const Config& params, const ModuleContext& context) = 0;

  /// Health after configuration; false when the module cannot do useful work any more.
  virtual bool ok() const { return true; }
};

class Source;
class Preprocessor;
class RegistrationBackend;
class GlobalLocalizer;
class Sink;
class FactorPlugin;
class Recorder;

/// The kind that goes with an interface type.
template <typename Interface>
struct KindOf;
template <>
struct KindOf<Source> {
  static constexpr ModuleKind value = ModuleKind::kSource;
};
template <>
struct KindOf<Preprocessor> {
  static constexpr ModuleKind value = ModuleKind::kPreprocess;
};
template <>
struct KindOf<RegistrationBackend> {
  static constexpr ModuleKind value = ModuleKind::kRegistration;
};
template <>
struct KindOf<GlobalLocalizer> {
  static constexpr ModuleKind value = ModuleKind::kGlobal;
};
template <>
struct KindOf<Sink> {
  static constexpr ModuleKind value = ModuleKind::kSink;
};
template <>
struct KindOf<FactorPlugin> {
  static constexpr ModuleKind value = ModuleKind::kFactor;
};
template <>
struct KindOf<Recorder> {
  static constexpr ModuleKind value = ModuleKind::kRecorder;
};

namespace detail {

inline void write_error(char* error, std::size_t size, const char* what) {
  if (error == nullptr || size == 0) return;
  std::strncpy(error, what, size - 1);
  error[size - 1] = '\0';
}

/// True when `Class` declares its parameters with `static settings_table()` (a SettingsTable).
template <typename Class, typename = void>
struct HasSettingsTable : std::false_type {};
template <typename Class>
struct HasSettingsTable<Class, std::void_t<decltype(Class::settings_table().table())>> : std::true_type {};

/// A module's parameter table: its settings_table()'s when it has one, else its parameters().
template <typename Class>
ParamTable parameters_of() {
  if constexpr (HasSettingsTable<Class>::value) {
    return Class::settings_table().table();
  } else {
    return Class::parameters();
  }
}

template <typename Class>
int describe_impl(void* table, char* error, std::size_t size) noexcept {
  try {
    *static_cast<ParamTable*>(table) = parameters_of<Class>();
    return 0;
  } catch (const std::exception& e) {
    write_error(error, size, e.what());
  } catch (...) {
    write_error(error, size, "unknown exception in parameters()");
  }
  return -1;
}

template <typename Interface, typename Class>
void* create_impl(char* error, std::size_t size) noexcept {
  try {
    Interface* object = new Class();
    return static_cast<void*>(object);
  } catch (const std::exception& e) {
    write_error(error, size, e.what());
  } catch (...) {
    write_error(error, size, "unknown exception in the constructor");
  }
  return nullptr;
}

template <typename Interface>
void destroy_impl(void* object) noexcept {
  try {
    delete static_cast<Interface*>(object);
  } catch (...) {
    // A throwing destructor must not take the host down; the object is gone either way.
  }
}

}  // namespace detail
}  // namespace tether

/// Defines the module entry point. `Interface` is one of the kind interfaces (tether::Source,
/// tether::Preprocessor, ...); `Class` derives from it, is default-constructible and has either
/// `static const tether::SettingsTable<S>& settings_table()` (the usual way: the table that also
/// reads the settings) or `static tether::ParamTable parameters()`. Use once per shared library.
#define TETHER_MODULE(Interface, Class, NAME, VERSION, DESCRIPTION)                                                     \
  extern "C" TETHER_EXPORT const tether_module_descriptor* tether_module_entry(void) {                                  \
    static const tether_module_descriptor descriptor = {TETHER_ABI_VERSION,                                             \
                                                        TETHER_CXX_ABI_TAG,                                             \
                                                        TETHER_EIGEN_VERSION,                                           \
                                                        TETHER_EIGEN_MAX_ALIGN,                                         \
                                                        static_cast<std::uint32_t>(::tether::KindOf<Interface>::value), \
                                                        NAME,                                                           \
                                                        VERSION,                                                        \
                                                        DESCRIPTION,                                                    \
                                                        &::tether::detail::describe_impl<Class>,                        \
                                                        &::tether::detail::create_impl<Interface, Class>,               \
                                                        &::tether::detail::destroy_impl<Interface>};                    \
    return &descriptor;                                                                                                 \
  }
