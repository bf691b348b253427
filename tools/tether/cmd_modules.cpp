// tether modules: every module on the search path, with its parameter table.
#include "commands.hpp"

#include <tether/engine/host.hpp>

#include <nlohmann/json.hpp>

#include <algorithm>
#include <array>
#include <cstdio>
#include <iostream>
#include <memory>

namespace tether::cli {
namespace {

struct ModulesOptions {
  bool json = false;
  std::string kind;
};

std::string range_text(const ParamSpec& p) {
  auto num = [](double v) {
    char b[32];
    std::snprintf(b, sizeof(b), "%g", v);
    return std::string(b);
  };
  if (p.type == ParamType::kEnum) {
    std::string out;
    for (const auto& c : p.choices) out += (out.empty() ? "" : "|") + c;
    return out;
  }
  if (p.min && p.max) return "[" + num(*p.min) + ", " + num(*p.max) + "]";
  if (p.min) return ">= " + num(*p.min);
  if (p.max) return "<= " + num(*p.max);
  return "";
}

std::string short_type(const ParamSpec& p) {
  switch (p.type) {
    case ParamType::kDoubleList: return p.list_size > 0 ? "number[" + std::to_string(p.list_size) + "]" : "number[]";
    case ParamType::kStringList: return "string[]";
    case ParamType::kInputPath: return "path";
    case ParamType::kOutputPath: return "out path";
    default: return to_string(p.type);
  }
}

int modules_main(const ModulesOptions& options) {
  ModuleKind filter{};
  if (!options.kind.empty() && !parse_module_kind(options.kind, filter)) {
    std::cerr << "tether modules: unknown kind '" << options.kind
              << "' (source, preprocess, registration, global, sink, factor, recorder)\n";
    return kExitInvalid;
  }
  ModuleHost host;
  std::vector<LoadProblem> problems;
  std::vector<ModuleInfo> modules = host.discover(&problems);
  if (!options.kind.empty()) {
    modules.erase(std::remove_if(modules.begin(), modules.end(), [&](const ModuleInfo& m) { return m.kind != filter; }),
                  modules.end());
  }
  std::sort(modules.begin(), modules.end(),
            [](const ModuleInfo& a, const ModuleInfo& b) { return a.kind != b.kind ? a.kind < b.kind : a.name < b.name; });

  if (options.json) {
    nlohmann::json out;
    out["search_path"] = host.search_path();
    out["modules"] = nlohmann::json::array();
    for (const ModuleInfo& m : modules) {
      nlohmann::json params = nlohmann::json::array();
      for (const ParamSpec& p : m.params.specs()) {
        nlohmann::json jp = {{"name", p.name}, {"type", to_string(p.type)}, {"default", p.default_value}, {"unit", p.unit},
                             {"doc", p.doc},   {"required", p.required}};
        if (p.min) jp["min"] = *p.min;
        if (p.max) jp["max"] = *p.max;
        if (!p.choices.empty()) jp["choices"] = p.choices;
        if (p.list_size > 0) jp["size"] = p.list_size;
        params.push_back(jp);
      }
      out["modules"].push_back({{"name", m.name},
                                {"kind", to_string(m.kind)},
                                {"version", m.version},
                                {"description", m.description},
                                {"path", m.path},
                                {"parameters", params}});
    }
    out["problems"] = nlohmann::json::array();
    for (const LoadProblem& p : problems) out["problems"].push_back({{"path", p.path}, {"reason", p.reason}});
    std::cout << out.dump(2) << "\n";
    return kExitOk;
  }

  if (modules.empty()) {
    std::cout << "no modules found; search path:\n";
    for (const auto& dir : host.search_path()) std::cout << "  " << dir << "\n";
  }
  for (const ModuleInfo& m : modules) {
    std::printf("%s/%s %s — %s\n  %s\n", to_string(m.kind), m.name.c_str(), m.version.c_str(), m.description.c_str(),
                m.path.c_str());
    if (m.params.empty()) {
      std::printf("    (no parameters)\n\n");
      continue;
    }
    // Columns sized to their content: name, type, default, range, unit, doc.
    std::vector<std::array<std::string, 6>> rows = {{"name", "type", "default", "range", "unit", "description"}};
    for (const ParamSpec& p : m.params.specs()) {
      const std::string fallback = p.required ? "(required)" : (p.default_value.empty() ? "-" : p.default_value);
      rows.push_back({p.name, short_type(p), fallback, range_text(p), p.unit, p.doc});
    }
    std::array<std::size_t, 6> width{};
    for (const auto& row : rows) {
      for (std::size_t c = 0; c < 5; ++c) width[c] = std::max(width[c], row[c].size());
    }
    for (const auto& row : rows) {
      std::string line = "    ";
      for (std::size_t c = 0; c < 5; ++c) line += row[c] + std::string(width[c] - row[c].size() + 2, ' ');
      std::printf("%s%s\n", line.c_str(), row[5].c_str());
    }
    std::printf("\n");
  }
  for (const LoadProblem& p : problems) std::fprintf(stderr, "skipped %s: %s\n", p.path.c_str(), p.reason.c_str());
  return kExitOk;
}

void add_modules_command(CLI::App& app, std::function<int()>& body) {
  auto options = std::make_shared<ModulesOptions>();
  CLI::App* sub = app.add_subcommand("modules", "List the modules found on the search path, with their parameters");
  sub->add_flag("--json", options->json, "machine-readable output");
  sub->add_option("--kind", options->kind, "only this kind (source, preprocess, registration, global, sink, factor, recorder)");
  sub->callback([options, &body] { body = [options] { return modules_main(*options); }; });
}

}  // namespace
TETHER_REGISTER_COMMAND(add_modules_command);
}  // namespace tether::cli
