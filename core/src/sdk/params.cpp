#include <tether/params.hpp>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <set>
#include <sstream>

namespace tether {

const char* to_string(ParamType type) {
  switch (type) {
    case ParamType::kBool: return "bool";
    case ParamType::kInt: return "int";
    case ParamType::kDouble: return "double";
    case ParamType::kString: return "string";
    case ParamType::kEnum: return "enum";
    case ParamType::kInputPath: return "path";
    case ParamType::kOutputPath: return "output path";
    case ParamType::kDoubleList: return "list of numbers";
    case ParamType::kStringList: return "list of strings";
    case ParamType::kAny: return "any";
  }
  return "?";
}

namespace {

std::string format_number(double value) {
  std::ostringstream out;
  out.precision(10);
  out << value;
  return out.str();
}

std::string format_list(const std::vector<double>& values) {
  std::string out = "[";
  for (std::size_t i = 0; i < values.size(); ++i) out += (i ? ", " : "") + format_number(values[i]);
  return out + "]";
}

std::string quote_join(const std::vector<std::string>& words) {
  std::string out;
  for (std::size_t i = 0; i < words.size(); ++i) out += (i ? ", " : "") + words[i];
  return out;
}

std::size_t edit_distance(const std::string& a, const std::string& b) {
  std::vector<std::size_t> row(b.size() + 1);
  for (std::size_t j = 0; j <= b.size(); ++j) row[j] = j;
  for (std::size_t i = 1; i <= a.size(); ++i) {
    std::size_t diagonal = row[0];
    row[0] = i;
    for (std::size_t j = 1; j <= b.size(); ++j) {
      const std::size_t above = row[j];
      row[j] = std::min({row[j] + 1, row[j - 1] + 1, diagonal + (a[i - 1] == b[j - 1] ? 0 : 1)});
      diagonal = above;
    }
  }
  return row[b.size()];
}

ParamSpec make_spec(const std::string& name, ParamType type, std::string default_value, const std::string& unit,
                    const std::string& doc) {
  ParamSpec spec;
  spec.name = name;
  spec.type = type;
  spec.default_value = std::move(default_value);
  spec.unit = unit;
  spec.doc = doc;
  return spec;
}

}  // namespace

ParamTable::Ref ParamTable::add(ParamSpec spec) {
  specs_.push_back(std::move(spec));
  return Ref(specs_.back());
}

ParamTable::Ref ParamTable::add_bool(const std::string& name, bool fallback, const std::string& doc) {
  return add(make_spec(name, ParamType::kBool, fallback ? "true" : "false", "", doc));
}

ParamTable::Ref ParamTable::add_int(const std::string& name, long long fallback, const std::string& unit,
                                    const std::string& doc) {
  return add(make_spec(name, ParamType::kInt, std::to_string(fallback), unit, doc));
}

ParamTable::Ref ParamTable::add_double(const std::string& name, double fallback, const std::string& unit,
                                       const std::string& doc) {
  return add(make_spec(name, ParamType::kDouble, format_number(fallback), unit, doc));
}

ParamTable::Ref ParamTable::add_string(const std::string& name, const std::string& fallback, const std::string& doc) {
  return add(make_spec(name, ParamType::kString, fallback, "", doc));
}

ParamTable::Ref ParamTable::add_enum(const std::string& name, const std::string& fallback, std::vector<std::string> choices,
                                     const std::string& doc) {
  ParamSpec spec = make_spec(name, ParamType::kEnum, fallback, "", doc);
  spec.choices = std::move(choices);
  return add(std::move(spec));
}

ParamTable::Ref ParamTable::add_input_path(const std::string& name, const std::string& fallback, const std::string& doc) {
  return add(make_spec(name, ParamType::kInputPath, fallback, "", doc));
}

ParamTable::Ref ParamTable::add_output_path(const std::string& name, const std::string& fallback, const std::string& doc) {
  return add(make_spec(name, ParamType::kOutputPath, fallback, "", doc));
}

ParamTable::Ref ParamTable::add_double_list(const std::string& name, const std::vector<double>& fallback, const std::string& unit,
                                            const std::string& doc) {
  return add(make_spec(name, ParamType::kDoubleList, fallback.empty() ? "" : format_list(fallback), unit, doc));
}

ParamTable::Ref ParamTable::add_string_list(const std::string& name, const std::vector<std::string>& fallback,
                                            const std::string& doc) {
  return add(make_spec(name, ParamType::kStringList, "[" + quote_join(fallback) + "]", "", doc));
}

ParamTable::Ref ParamTable::add_any(const std::string& name, const std::string& doc) {
  return add(make_spec(name, ParamType::kAny, "", "", doc));
}

const ParamSpec* ParamTable::find(const std::string& name) const {
  for (const ParamSpec& spec : specs_) {
    if (spec.name == name) return &spec;
  }
  return nullptr;
}

std::string Diagnostic::to_string() const {
  const std::string where_text = where.to_string();
  return where_text.empty() ? message : where_text + ": " + message;
}

std::optional<std::string> did_you_mean(const std::string& word, const std::vector<std::string>& candidates) {
  std::optional<std::string> best;
  std::size_t best_distance = std::max<std::size_t>(2, word.size() / 3) + 1;
  for (const std::string& candidate : candidates) {
    std::size_t d = edit_distance(word, candidate);
    // A prefix ("max" for "max_range") is also a likely slip.
    if (candidate.rfind(word, 0) == 0 && word.size() >= 3) d = std::min<std::size_t>(d, 1);
    if (d < best_distance) {
      best_distance = d;
      best = candidate;
    }
  }
  return best;
}

namespace {

void check_range(const ParamSpec& spec, double value, const Config& node, std::vector<Diagnostic>& out) {
  if (!std::isfinite(value)) {
    out.push_back({node.location(), "must be a finite number, got " + node.scalar()});
    return;
  }
  const bool low = spec.min && value < *spec.min;
  const bool high = spec.max && value > *spec.max;
  if (!low && !high) return;
  std::string range;
  if (spec.min && spec.max) {
    range = "must be in [" + format_number(*spec.min) + ", " + format_number(*spec.max) + "]";
  } else if (spec.min) {
    range = "must be >= " + format_number(*spec.min);
  } else {
    range = "must be <= " + format_number(*spec.max);
  }
  out.push_back({node.location(), range + (spec.unit.empty() ? "" : " " + spec.unit) + ", got " + format_number(value)});
}

void check_value(const ParamSpec& spec, const Config& node, const ValidationOptions& options, std::vector<Diagnostic>& out) {
  try {
    switch (spec.type) {
      case ParamType::kBool: node.as<bool>(); break;
      case ParamType::kInt: {
        const long long value = node.as<long long>();
        check_range(spec, static_cast<double>(value), node, out);
        break;
      }
      case ParamType::kDouble: check_range(spec, node.as<double>(), node, out); break;
      case ParamType::kString:
      case ParamType::kOutputPath: node.as<std::string>(); break;
      case ParamType::kEnum: {
        const std::string value = node.as<std::string>();
        if (std::find(spec.choices.begin(), spec.choices.end(), value) == spec.choices.end()) {
          std::string message = "'" + value + "' is not one of: " + quote_join(spec.choices);
          if (auto hint = did_you_mean(value, spec.choices)) message += " (did you mean '" + *hint + "'?)";
          out.push_back({node.location(), message});
        }
        break;
      }
      case ParamType::kInputPath: {
        const std::string value = node.as<std::string>();
        if (options.check_paths && !value.empty()) {
          const std::string resolved = node.resolve_path(value);
          if (!std::filesystem::exists(resolved)) out.push_back({node.location(), "no such file or folder: " + resolved});
        }
        break;
      }
      case ParamType::kDoubleList: {
        const std::vector<double> values = node.as<std::vector<double>>();
        if (spec.list_size > 0 && static_cast<int>(values.size()) != spec.list_size) {
          out.push_back(
              {node.location(), "expected " + std::to_string(spec.list_size) + " numbers, got " + std::to_string(values.size())});
        }
        for (std::size_t i = 0; i < values.size(); ++i) check_range(spec, values[i], node[i], out);
        break;
      }
      case ParamType::kStringList: node.as<std::vector<std::string>>(); break;
      case ParamType::kAny: break;
    }
  } catch (const ConfigError& e) {
    out.push_back({e.where(), e.reason()});
  }
}

// Walks the keys of a map node, whose dotted prefix is `prefix`.
void walk(const Config& node, const std::string& prefix, const ParamTable& table, const ValidationOptions& options,
          std::vector<Diagnostic>& out) {
  std::vector<std::string> here;  // names valid at this level, for did-you-mean
  std::set<std::string> groups;
  for (const ParamSpec& spec : table.specs()) {
    if (spec.name.rfind(prefix, 0) != 0) continue;
    const std::string rest = spec.name.substr(prefix.size());
    const std::size_t dot = rest.find('.');
    if (dot == std::string::npos) {
      here.push_back(rest);
    } else if (groups.insert(rest.substr(0, dot)).second) {
      here.push_back(rest.substr(0, dot));
    }
  }
  if (prefix.empty()) here.insert(here.end(), options.reserved_keys.begin(), options.reserved_keys.end());

  for (const std::string& key : node.keys()) {
    if (prefix.empty() &&
        std::find(options.reserved_keys.begin(), options.reserved_keys.end(), key) != options.reserved_keys.end()) {
      continue;
    }
    const Config child = node[key];
    const std::string full = prefix + key;
    if (const ParamSpec* spec = table.find(full)) {
      check_value(*spec, child, options, out);
    } else if (groups.count(key)) {
      if (child.is_map()) {
        walk(child, full + ".", table, options, out);
      } else {
        out.push_back({child.location(), "expected a map of parameters"});
      }
    } else {
      std::string message = "unknown key '" + key + "'";
      if (auto hint = did_you_mean(key, here)) {
        message += " (did you mean '" + *hint + "'?)";
      } else if (!here.empty()) {
        message += "; valid keys: " + quote_join(here);
      } else {
        message += "; this section takes no parameters";
      }
      out.push_back({child.location(), message});
    }
  }
}

// The node at dotted `name` below `node`, undefined if any part is missing.
Config lookup(const Config& node, const std::string& name) {
  Config current = node;
  std::size_t start = 0;
  while (true) {
    const std::size_t dot = name.find('.', start);
    current = current[name.substr(start, dot == std::string::npos ? std::string::npos : dot - start)];
    if (dot == std::string::npos || !current.is_defined()) return current;
    start = dot + 1;
  }
}

}  // namespace

void validate(const Config& node, const ParamTable& table, const ValidationOptions& options, std::vector<Diagnostic>& out) {
  if (node.is_defined() && !node.is_map() && node.kind() != Config::Kind::kNull) {
    out.push_back({node.location(), "expected a map of parameters"});
    return;
  }
  if (node.is_map()) walk(node, "", table, options, out);
  for (const ParamSpec& spec : table.specs()) {
    if (spec.required && !lookup(node, spec.name).is_defined()) {
      SourceLocation where = node.location();
      where.path = where.path.empty() ? spec.name : where.path + "." + spec.name;
      out.push_back({where, "missing required key (" + spec.doc + ")"});
    }
  }
}

namespace {

bool is_string_type(ParamType type) {
  return type == ParamType::kString || type == ParamType::kEnum || type == ParamType::kInputPath ||
         type == ParamType::kOutputPath;
}

// A YAML double-quoted scalar, so that defaults like "map:x.pcd" or "yes" stay strings.
std::string yaml_quote(const std::string& text) {
  std::string out = "\"";
  for (char c : text) {
    if (c == '"' || c == '\\') out.push_back('\\');
    out.push_back(c);
  }
  return out + "\"";
}

}  // namespace

Config with_defaults(const Config& node, const ParamTable& table) {
  Config out = node.is_map() ? node.clone() : Config();
  for (const ParamSpec& spec : table.specs()) {
    if (spec.required || spec.default_value.empty() || spec.type == ParamType::kAny) continue;
    if (lookup(out, spec.name).is_defined()) continue;
    out.set(spec.name, is_string_type(spec.type) ? yaml_quote(spec.default_value) : spec.default_value, "<default>");
  }
  return out;
}

}  // namespace tether
