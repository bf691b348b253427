// Every SDK header (sdk_headers.cpp, generated beside this file) in a program that links
// tether::sdk alone: a header that needed the engine would not compile or link here.
#include <tether/module.hpp>
#include <tether/params.hpp>
#include <tether/status.hpp>

#include <cstdio>
#include <string>

int main() {
  tether::ParamTable table;
  table.add_double("leaf", 0.1, "m", "voxel edge length");
  const tether::Status status = tether::Status::error(tether::Status::Code::kAbiMismatch, "x");
  const bool ok =
      table.specs().size() == 1 && !status.is_ok() && std::string(tether::to_string(tether::ModuleKind::kFactor)) == "factor";
  std::puts(ok ? "sdk headers: ok" : "sdk headers: the SDK library misbehaves");
  return ok ? 0 : 1;
}
