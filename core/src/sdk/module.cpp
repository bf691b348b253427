#include <tether/log.hpp>
#include <tether/module.hpp>

namespace tether {

namespace {
constexpr ModuleKind kAllKinds[] = {ModuleKind::kSource, ModuleKind::kPreprocess, ModuleKind::kRegistration, ModuleKind::kGlobal,
                                    ModuleKind::kSink,   ModuleKind::kFactor,     ModuleKind::kRecorder};
}

const char* to_string(ModuleKind kind) {
  switch (kind) {
    case ModuleKind::kSource: return "source";
    case ModuleKind::kPreprocess: return "preprocess";
    case ModuleKind::kRegistration: return "registration";
    case ModuleKind::kGlobal: return "global";
    case ModuleKind::kSink: return "sink";
    case ModuleKind::kFactor: return "factor";
    case ModuleKind::kRecorder: return "recorder";
  }
  return "unknown";
}

bool parse_module_kind(const std::string& word, ModuleKind& kind) {
  for (ModuleKind k : kAllKinds) {
    if (word == to_string(k)) {
      kind = k;
      return true;
    }
  }
  return false;
}

bool is_valid_kind(std::uint32_t kind) {
  for (ModuleKind k : kAllKinds) {
    if (static_cast<std::uint32_t>(k) == kind) return true;
  }
  return false;
}

bool set_log_level(const std::string& level) {
  const spdlog::level::level_enum parsed = spdlog::level::from_str(level);
  // from_str returns `off` for anything it does not know; only accept "off" when asked for.
  if (parsed == spdlog::level::off && level != "off") return false;
  spdlog::set_level(parsed);
  return true;
}

}  // namespace tether
