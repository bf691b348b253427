// Parameter declarations: every module says which keys it takes, with type, default, unit,
// range and a one-line doc. `tether check` validates pipelines against these tables and
// `tether modules` prints them; they are the single place a parameter is documented.
#pragma once

#include <tether/config.hpp>

#include <optional>
#include <string>
#include <vector>

namespace tether {

enum class ParamType {
  kBool,
  kInt,
  kDouble,
  kString,
  kEnum,        ///< a string from `choices`
  kInputPath,   ///< a file or folder that must exist (relative to the pipeline file)
  kOutputPath,  ///< a file to be written (its folder is created when needed)
  kDoubleList,  ///< a sequence of numbers, of length `list_size` when that is > 0
  kStringList,  ///< a sequence of strings
  kAny,         ///< any YAML (validated by the module itself at configure time)
};

const char* to_string(ParamType type);

/// One declared parameter. Nested keys use dots: "imu.acc_noise" is `imu: { acc_noise: ... }`.
struct ParamSpec {
  std::string name;  ///< key, dotted for nested maps
  ParamType type = ParamType::kDouble;
  std::string default_value;         ///< YAML text of the default; empty when required or when there is none
  std::string unit;                  ///< "m", "s", "rad", "deg", "Hz", "" when unitless
  std::string doc;                   ///< one line
  bool required = false;             ///< must be given (no default)
  std::optional<double> min;         ///< inclusive lower bound for numbers (each element for lists)
  std::optional<double> max;         ///< inclusive upper bound
  std::vector<std::string> choices;  ///< for kEnum
  int list_size = 0;                 ///< for kDoubleList: required length, 0 = any
};

/// The parameter table of a module or of a core section. Built with a fluent API:
///   ParamTable t;
///   t.add_double("leaf", s.leaf, "m", "voxel edge length").range(0.001, 100.0);
class ParamTable {
 public:
  /// Handle to refine the parameter that was just added.
  class Ref {
   public:
    explicit Ref(ParamSpec& spec) : spec_(&spec) {}
    Ref& range(double min, double max) {
      spec_->min = min;
      spec_->max = max;
      return *this;
    }
    Ref& at_least(double min) {
      spec_->min = min;
      return *this;
    }
    Ref& at_most(double max) {
      spec_->max = max;
      return *this;
    }
    Ref& required() {
      spec_->required = true;
      spec_->default_value.clear();
      return *this;
    }
    Ref& size(int n) {
      spec_->list_size = n;
      return *this;
    }

   private:
    ParamSpec* spec_;
  };

  Ref add(ParamSpec spec);
  Ref add_bool(const std::string& name, bool fallback, const std::string& doc);
  Ref add_int(const std::string& name, long long fallback, const std::string& unit, const std::string& doc);
  Ref add_double(const std::string& name, double fallback, const std::string& unit, const std::string& doc);
  Ref add_string(const std::string& name, const std::string& fallback, const std::string& doc);
  Ref add_enum(const std::string& name, const std::string& fallback, std::vector<std::string> choices, const std::string& doc);
  /// An input file or folder; `fallback` may be empty (then the parameter is optional unless marked required).
  Ref add_input_path(const std::string& name, const std::string& fallback, const std::string& doc);
  Ref add_output_path(const std::string& name, const std::string& fallback, const std::string& doc);
  Ref add_double_list(const std::string& name, const std::vector<double>& fallback, const std::string& unit,
                      const std::string& doc);
  Ref add_string_list(const std::string& name, const std::vector<std::string>& fallback, const std::string& doc);
  Ref add_any(const std::string& name, const std::string& doc);

  const std::vector<ParamSpec>& specs() const { return specs_; }
  const ParamSpec* find(const std::string& name) const;
  bool empty() const { return specs_.empty(); }

 private:
  std::vector<ParamSpec> specs_;
};

/// One problem found while validating a configuration.
struct Diagnostic {
  SourceLocation where;
  std::string message;
  /// "pipeline.yaml:12: preprocess[1].leaf: must be in [0.001, 100], got -1"
  std::string to_string() const;
};

/// Keys that a section may carry besides its parameters (e.g. "module", "name").
struct ValidationOptions {
  std::vector<std::string> reserved_keys;
  bool check_paths = true;  ///< check that input paths exist
};

/// Checks `node` (a map) against `table` and appends every problem to `out`: unknown keys (with a
/// did-you-mean), wrong types, values out of range or not among the choices, missing required
/// keys, input paths that do not exist. Never throws.
void validate(const Config& node, const ParamTable& table, const ValidationOptions& options, std::vector<Diagnostic>& out);

/// A copy of `node` in which every parameter of `table` that is absent and has a default is set
/// to it, so that modules can read all of their parameters with Config::get.
Config with_defaults(const Config& node, const ParamTable& table);

/// The closest candidate to `word` by edit distance, if it is close enough to be a likely typo.
std::optional<std::string> did_you_mean(const std::string& word, const std::vector<std::string>& candidates);

}  // namespace tether
