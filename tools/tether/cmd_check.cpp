// tether check PIPELINE.yaml: validates a whole pipeline without running it.
#include "commands.hpp"

#include <tether/engine/pipeline.hpp>

#include <iostream>
#include <memory>

namespace tether::cli {
namespace {

struct CheckOptions {
  std::string pipeline;
  std::vector<std::string> sets;
};

int check_main(const CheckOptions& options) {
  std::vector<Diagnostic> problems;
  auto pipeline = load_pipeline(options.pipeline, options.sets, problems);
  if (pipeline) {
    ModuleHost host;
    std::vector<Diagnostic> more = check_pipeline(*pipeline, host);
    problems.insert(problems.end(), more.begin(), more.end());
  }
  for (const Diagnostic& d : problems) std::cerr << d.to_string() << "\n";
  if (!problems.empty()) {
    std::cerr << options.pipeline << ": " << problems.size() << (problems.size() == 1 ? " problem" : " problems") << "\n";
    return kExitInvalid;
  }
  std::cout << options.pipeline << ": ok\n";
  return kExitOk;
}

void add_check_command(CLI::App& app, std::function<int()>& body) {
  auto options = std::make_shared<CheckOptions>();
  CLI::App* sub = app.add_subcommand("check", "Validate a pipeline without running it; exit status 2 when anything is wrong");
  sub->add_option("pipeline", options->pipeline, "pipeline YAML file")->required();
  sub->add_option("--set", options->sets, "override a key: --set a.b.c=value (repeatable)");
  sub->callback([options, &body] { body = [options] { return check_main(*options); }; });
}

}  // namespace
TETHER_REGISTER_COMMAND(add_check_command);
}  // namespace tether::cli
