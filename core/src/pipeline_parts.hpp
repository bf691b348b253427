// Pieces of the pipeline that the session builder and the run share (not installed).
#pragma once

#include <tether/config.hpp>
#include <tether/engine/host.hpp>
#include <tether/engine/pipeline.hpp>
#include <tether/status.hpp>
#include <tether/types.hpp>

#include <memory>
#include <string>

namespace tether::detail {

/// The section named `key`, or null.
const PipelineSection* find_section(const std::string& key);

/// A module instance's name: its `name:`, else its module's.
std::string instance_name(const Config& node, const std::string& module_key);

/// Creates and configures the module named by node[module_key] (ModuleHost::create_configured),
/// its instance named by the node; errors name the instance.
template <typename Interface>
Result<std::shared_ptr<Interface>> make_module(const ModuleHost& host, const Config& node, const std::string& module_key,
                                               const ModuleContext& base_context) {
  ModuleContext context = base_context;
  context.instance_name = instance_name(node, module_key);
  return host.create_configured<Interface>(node[module_key].scalar(), node, context);
}

}  // namespace tether::detail
