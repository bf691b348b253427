// Pieces of the pipeline that the session builder and the run share (not installed).
#pragma once

#include <tether/config.hpp>
#include <tether/estimator/estimator.hpp>
#include <tether/host.hpp>
#include <tether/pipeline.hpp>
#include <tether/status.hpp>
#include <tether/types.hpp>

#include <memory>
#include <string>

namespace tether::detail {

/// The section named `key`, or null.
const PipelineSection* find_section(const std::string& key);

/// A module instance's name: its `name:`, else its module's.
std::string instance_name(const Config& node, const std::string& module_key);

/// A pose from [x y z roll pitch yaw] (m, rad; R = Rz(yaw) Ry(pitch) Rx(roll)) or [x y z qx qy qz qw].
Result<Isometry3> parse_extrinsic(const Config& node);

/// The estimator's settings from the pipeline's `estimator:` and `init:` sections (with defaults).
EstimatorSettings estimator_settings(const Config& est, const Config& init, int threads);

/// Creates and configures the module named by node[module_key]; errors name the instance.
template <typename Interface>
Result<std::shared_ptr<Interface>> make_module(const ModuleHost& host, const Config& node, ModuleKind kind,
                                               const std::string& module_key, const ModuleContext& base_context) {
  const std::string name = node[module_key].scalar();
  auto info = host.find(kind, name);
  if (!info) return info.status();
  auto object = host.create_from_file<Interface>(info->path);
  if (!object) return object.status();
  ModuleContext context = base_context;
  context.instance_name = instance_name(node, module_key);
  Status status;
  try {
    status = (*object)->configure(with_defaults(node, info->params), context);
  } catch (const std::exception& e) {
    status = Status::error(Status::Code::kInvalidArgument, e.what());
  }
  if (!status) {
    return Status::error(status.code(), std::string(to_string(kind)) + " '" + context.instance_name + "': " + status.message());
  }
  return object;
}

}  // namespace tether::detail
