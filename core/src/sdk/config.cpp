#include <tether/config.hpp>

#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <cctype>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>

namespace tether {

std::string SourceLocation::to_string() const {
  std::ostringstream out;
  if (!file.empty()) {
    out << file;
    if (line > 0) out << ':' << line;
  }
  if (!path.empty()) {
    if (!file.empty()) out << ": ";
    out << path;
  }
  return out.str();
}

ConfigError::ConfigError(SourceLocation where, const std::string& reason)
    : std::runtime_error(where.to_string().empty() ? reason : where.to_string() + ": " + reason),
      where_(std::move(where)),
      reason_(reason) {}

namespace {

// State shared by every node of one document.
struct Document {
  std::string file;                           ///< name used in messages
  std::string base_dir;                       ///< folder of the file
  std::map<std::string, std::string> origin;  ///< key path -> "<command line>" / "<default>"
};

std::string join_key(const std::string& parent, const std::string& key) { return parent.empty() ? key : parent + "." + key; }

std::string join_index(const std::string& parent, std::size_t index) { return parent + "[" + std::to_string(index) + "]"; }

std::string describe_value(const YAML::Node& node) {
  switch (node.Type()) {
    case YAML::NodeType::Scalar: return "'" + node.Scalar() + "'";
    case YAML::NodeType::Sequence: return "a list";
    case YAML::NodeType::Map: return "a map";
    case YAML::NodeType::Null: return "nothing (null)";
    default: return "nothing";
  }
}

// Splits "a.b[2].c" or "a.b.2.c" into {"a", "b", "2", "c"}.
std::vector<std::string> split_path(const std::string& path) {
  std::vector<std::string> parts;
  std::string current;
  for (char c : path) {
    if (c == '.' || c == '[' || c == ']') {
      if (!current.empty()) parts.push_back(current);
      current.clear();
    } else {
      current.push_back(c);
    }
  }
  if (!current.empty()) parts.push_back(current);
  return parts;
}

bool is_index(const std::string& s) {
  return !s.empty() && std::all_of(s.begin(), s.end(), [](unsigned char c) { return std::isdigit(c); });
}

}  // namespace

struct Config::Impl {
  std::shared_ptr<Document> doc;
  YAML::Node node;
  std::string path;     ///< key path of this node
  bool defined = true;  ///< false for a missing child
  int parent_line = 0;  ///< for missing children: line of the parent (best location we have)
};

Config::Config() : impl_(std::make_shared<Impl>()) {
  impl_->doc = std::make_shared<Document>();
  impl_->node = YAML::Node(YAML::NodeType::Map);
}

Config::Config(std::shared_ptr<Impl> impl) : impl_(std::move(impl)) {}
Config::~Config() = default;
Config::Config(const Config&) = default;
Config& Config::operator=(const Config&) = default;

Config Config::load_file(const std::string& path) {
  std::error_code ec;
  if (std::filesystem::is_directory(path, ec)) throw ConfigError(SourceLocation{path, 0, 0, ""}, "is a folder, not a YAML file");
  std::ifstream in(path);
  if (!in) {
    throw ConfigError(SourceLocation{path, 0, 0, ""}, std::filesystem::exists(path) ? "cannot read the file" : "no such file");
  }
  std::stringstream buffer;
  buffer << in.rdbuf();
  Config config = parse(buffer.str(), path);
  std::filesystem::path parent = std::filesystem::path(path).parent_path();
  config.impl_->doc->base_dir = parent.empty() ? "." : parent.string();
  return config;
}

Config Config::parse(const std::string& text, const std::string& name) {
  auto impl = std::make_shared<Impl>();
  impl->doc = std::make_shared<Document>();
  impl->doc->file = name;
  try {
    impl->node = YAML::Load(text);
  } catch (const YAML::ParserException& e) {
    SourceLocation where{name, e.mark.line >= 0 ? e.mark.line + 1 : 0, e.mark.column >= 0 ? e.mark.column + 1 : 0, ""};
    throw ConfigError(where, "malformed YAML: " + e.msg);
  }
  if (!impl->node.IsDefined() || impl->node.IsNull()) impl->node = YAML::Node(YAML::NodeType::Map);
  return Config(impl);
}

Config::Kind Config::kind() const {
  if (!impl_->defined || !impl_->node.IsDefined()) return Kind::kUndefined;
  switch (impl_->node.Type()) {
    case YAML::NodeType::Null: return Kind::kNull;
    case YAML::NodeType::Scalar: return Kind::kScalar;
    case YAML::NodeType::Sequence: return Kind::kSequence;
    case YAML::NodeType::Map: return Kind::kMap;
    default: return Kind::kUndefined;
  }
}

bool Config::has(const std::string& key) const {
  if (!is_map()) return false;
  const YAML::Node& node = impl_->node;
  return static_cast<bool>(node[key]);
}

Config Config::operator[](const std::string& key) const {
  auto child = std::make_shared<Impl>();
  child->doc = impl_->doc;
  child->path = join_key(impl_->path, key);
  const YAML::Node& node = impl_->node;
  if (is_map() && node[key]) {
    child->node.reset(node[key]);
  } else {
    child->defined = false;
    child->parent_line = location().line;
  }
  return Config(child);
}

Config Config::operator[](std::size_t index) const {
  auto child = std::make_shared<Impl>();
  child->doc = impl_->doc;
  child->path = join_index(impl_->path, index);
  if (is_sequence() && index < impl_->node.size()) {
    const YAML::Node& node = impl_->node;
    child->node.reset(node[index]);
  } else {
    child->defined = false;
    child->parent_line = location().line;
  }
  return Config(child);
}

std::size_t Config::size() const { return (is_map() || is_sequence()) ? impl_->node.size() : 0; }

std::vector<std::string> Config::keys() const {
  std::vector<std::string> out;
  if (!is_map()) return out;
  for (const auto& kv : impl_->node) out.push_back(kv.first.Scalar());
  return out;
}

std::string Config::scalar() const { return is_scalar() ? impl_->node.Scalar() : std::string(); }

SourceLocation Config::location() const {
  SourceLocation where;
  where.path = impl_->path;
  where.file = impl_->doc->file;
  // Overrides and defaults have no line in the file; name where they came from instead.
  for (const auto& [path, origin] : impl_->doc->origin) {
    if (impl_->path == path || impl_->path.rfind(path + ".", 0) == 0 || impl_->path.rfind(path + "[", 0) == 0) {
      where.file = origin;
      return where;
    }
  }
  if (impl_->defined && impl_->node.IsDefined()) {
    YAML::Mark mark = impl_->node.Mark();
    if (mark.line >= 0) {
      where.line = mark.line + 1;
      where.column = mark.column + 1;
    }
  } else {
    where.line = impl_->parent_line;
  }
  return where;
}

std::string Config::base_dir() const { return impl_->doc->base_dir; }

std::string Config::resolve_path(const std::string& path) const {
  if (path.empty()) return path;
  std::filesystem::path p(path);
  if (p.is_absolute() || impl_->doc->base_dir.empty()) return path;
  return (std::filesystem::path(impl_->doc->base_dir) / p).lexically_normal().string();
}

namespace {

template <typename T>
T convert_scalar(const YAML::Node& node, const SourceLocation& where, const char* expected) {
  if (!node.IsScalar()) throw ConfigError(where, std::string("expected ") + expected + ", got " + describe_value(node));
  try {
    return node.as<T>();
  } catch (const YAML::Exception&) {
    throw ConfigError(where, std::string("expected ") + expected + ", got " + describe_value(node));
  }
}

template <typename T>
std::vector<T> convert_list(const YAML::Node& node, const SourceLocation& where, const char* expected) {
  if (!node.IsSequence())
    throw ConfigError(where, std::string("expected a list of ") + expected + ", got " + describe_value(node));
  std::vector<T> out;
  out.reserve(node.size());
  for (std::size_t i = 0; i < node.size(); ++i) {
    SourceLocation element = where;
    element.path = join_index(where.path, i);
    out.push_back(convert_scalar<T>(node[i], element, expected));
  }
  return out;
}

}  // namespace

#define TETHER_CONFIG_AS(T, EXPECTED, CONVERT)               \
  template <>                                                \
  T Config::as<T>() const {                                  \
    if (!impl_->defined || !impl_->node.IsDefined()) {       \
      throw ConfigError(location(), "missing required key"); \
    }                                                        \
    return CONVERT(impl_->node, location(), EXPECTED);       \
  }

TETHER_CONFIG_AS(bool, "true or false", convert_scalar<bool>)
TETHER_CONFIG_AS(int, "an integer", convert_scalar<int>)
TETHER_CONFIG_AS(long, "an integer", convert_scalar<long>)
TETHER_CONFIG_AS(long long, "an integer", convert_scalar<long long>)
TETHER_CONFIG_AS(unsigned, "a non-negative integer", convert_scalar<unsigned>)
TETHER_CONFIG_AS(unsigned long, "a non-negative integer", convert_scalar<unsigned long>)
TETHER_CONFIG_AS(double, "a number", convert_scalar<double>)
TETHER_CONFIG_AS(float, "a number", convert_scalar<float>)
TETHER_CONFIG_AS(std::string, "a string", convert_scalar<std::string>)
TETHER_CONFIG_AS(std::vector<double>, "numbers", convert_list<double>)
TETHER_CONFIG_AS(std::vector<int>, "integers", convert_list<int>)
TETHER_CONFIG_AS(std::vector<std::string>, "strings", convert_list<std::string>)
#undef TETHER_CONFIG_AS

void Config::set(const std::string& dotted_path, const std::string& value_text, const std::string& origin) {
  const std::vector<std::string> parts = split_path(dotted_path);
  SourceLocation where{origin, 0, 0, dotted_path};
  if (parts.empty()) throw ConfigError(where, "empty key path");
  YAML::Node value;
  try {
    value = YAML::Load(value_text);
  } catch (const YAML::ParserException& e) {
    throw ConfigError(where, "malformed YAML value '" + value_text + "': " + e.msg);
  }

  YAML::Node current;
  current.reset(impl_->node);
  std::string path = impl_->path;
  std::string created;
  for (std::size_t i = 0; i < parts.size(); ++i) {
    const std::string& part = parts[i];
    const bool last = i + 1 == parts.size();
    if (current.IsSequence()) {
      if (!is_index(part))
        throw ConfigError(SourceLocation{"<command line>", 0, 0, path}, "is a list; use an index, not '" + part + "'");
      const std::size_t index = std::stoul(part);
      if (index >= current.size()) {
        throw ConfigError(SourceLocation{"<command line>", 0, 0, path},
                          "index " + part + " is out of range (the list has " + std::to_string(current.size()) + " elements)");
      }
      path = join_index(path, index);
      if (last) {
        current[index] = value;
      } else {
        YAML::Node next = current[index];
        current.reset(next);
      }
    } else if (current.IsMap() || current.IsNull() || !current.IsDefined()) {
      path = join_key(path, part);
      // The first key this override creates is where the new values come from.
      const YAML::Node& existing = current;
      if (created.empty() && !(existing.IsMap() && existing[part])) created = path;
      if (last) {
        current[part] = value;
      } else {
        YAML::Node next = current[part];
        current.reset(next);
      }
    } else {
      throw ConfigError(SourceLocation{"<command line>", 0, 0, path}, "is a scalar, it has no key '" + part + "'");
    }
  }
  impl_->doc->origin[created.empty() ? path : created] = origin;
}

void Config::set_child(const std::string& key, const Config& value) {
  if (!is_map()) throw ConfigError(location(), "not a map");
  impl_->node[key] = YAML::Clone(value.impl_->node);
}

Config Config::clone() const {
  auto copy = std::make_shared<Impl>(*impl_);
  copy->doc = std::make_shared<Document>(*impl_->doc);
  copy->node = YAML::Clone(impl_->node);
  return Config(copy);
}

std::string Config::dump() const {
  if (!impl_->defined) return "";
  YAML::Emitter out;
  out << impl_->node;
  return out.c_str();
}

std::optional<std::pair<std::string, std::string>> parse_assignment(const std::string& text) {
  const std::size_t eq = text.find('=');
  if (eq == std::string::npos || eq == 0) return std::nullopt;
  return std::make_pair(text.substr(0, eq), text.substr(eq + 1));
}

void apply_overrides(Config& config, const std::vector<std::string>& assignments, const std::string& origin) {
  for (const std::string& assignment : assignments) {
    const auto parsed = parse_assignment(assignment);
    if (!parsed) throw ConfigError(SourceLocation{origin, 0, 0, assignment}, "expected key.path=value");
    config.set(parsed->first, parsed->second, origin);
  }
}

}  // namespace tether
