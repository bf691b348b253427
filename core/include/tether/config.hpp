// A configuration node: typed, read-only access to one node of a YAML document that remembers
// where it came from (file, line, key path), so that every error can point at its source.
//
// yaml-cpp stays behind this interface; modules never see its types.
#pragma once

#include <memory>
#include <optional>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

namespace tether {

/// Where a value was written: "pipeline.yaml:12:5" and the key path "preprocess[1].leaf".
struct SourceLocation {
  std::string file;  ///< file name as given, or "<command line>" for --set, or "<default>"
  int line = 0;      ///< 1-based; 0 when unknown
  int column = 0;    ///< 1-based; 0 when unknown
  std::string path;  ///< key path from the document root, e.g. "sinks[0].path"

  /// "file:line: path" (omitting what is unknown).
  std::string to_string() const;
};

/// Thrown by Config's typed accessors when a value is missing or has the wrong type. Its what()
/// reads "pipeline.yaml:12: preprocess[1].leaf: expected a number, got 'abc'".
class ConfigError : public std::runtime_error {
 public:
  ConfigError(SourceLocation where, const std::string& reason);
  const SourceLocation& where() const { return where_; }
  const std::string& reason() const { return reason_; }

 private:
  SourceLocation where_;
  std::string reason_;
};

/// A node of a configuration tree. Copies are cheap and share the underlying document.
/// Not thread-safe for concurrent modification; concurrent reads are fine.
class Config {
 public:
  enum class Kind { kUndefined, kNull, kScalar, kSequence, kMap };

  /// An empty map (no file).
  Config();
  ~Config();
  Config(const Config&);
  Config& operator=(const Config&);

  /// Parses a YAML file. Throws ConfigError naming the file and line on malformed YAML or an unreadable file.
  static Config load_file(const std::string& path);
  /// Parses YAML text; `name` is used in error messages in place of a file name.
  static Config parse(const std::string& text, const std::string& name = "<string>");

  Kind kind() const;
  bool is_defined() const { return kind() != Kind::kUndefined; }
  bool is_map() const { return kind() == Kind::kMap; }
  bool is_sequence() const { return kind() == Kind::kSequence; }
  bool is_scalar() const { return kind() == Kind::kScalar; }

  /// True when this map has `key`.
  bool has(const std::string& key) const;
  /// Child of a map. Returns an undefined node (whose location names the missing key) if absent.
  Config operator[](const std::string& key) const;
  /// Element of a sequence.
  Config operator[](std::size_t index) const;
  /// Number of elements of a sequence or map; 0 for scalars.
  std::size_t size() const;
  /// Keys of a map, in document order.
  std::vector<std::string> keys() const;

  /// Typed value of this node. Supported T: bool, int, std::int64_t, unsigned, double, float,
  /// std::string, std::vector<double>, std::vector<int>, std::vector<std::string>.
  /// Throws ConfigError when the node is missing or does not convert.
  template <typename T>
  T as() const;
  /// Typed value of child `key`; throws ConfigError if missing or of the wrong type.
  template <typename T>
  T get(const std::string& key) const {
    return (*this)[key].template as<T>();
  }
  /// Typed value of child `key`, or `fallback` if the key is absent (wrong types still throw).
  template <typename T>
  T get_or(const std::string& key, const T& fallback) const {
    return has(key) ? get<T>(key) : fallback;
  }

  /// The scalar text of this node as written ("0.1", "true", "map.pcd").
  std::string scalar() const;

  /// Where this node was written.
  SourceLocation location() const;
  /// Directory of the file this node came from ("" if none); relative paths resolve against it.
  std::string base_dir() const;
  /// Resolves a relative path against base_dir(); absolute paths and empty strings are returned as is.
  std::string resolve_path(const std::string& path) const;

  /// Sets the value at `dotted_path` ("a.b.c", "preprocess.1.leaf" or "sinks[0].path") to the
  /// YAML value `value_text`, creating maps as needed. Used for `--set a.b.c=value`.
  /// Throws ConfigError if the path goes through a scalar or an index is out of range.
  /// `origin` is what error messages name as the value's source instead of a file line.
  void set(const std::string& dotted_path, const std::string& value_text, const std::string& origin = "<command line>");
  /// Sets child `key` of this map to a copy of `value` (deep copy).
  void set_child(const std::string& key, const Config& value);

  /// A deep copy that no longer shares state with this node.
  Config clone() const;
  /// YAML text of this node.
  std::string dump() const;

 private:
  struct Impl;
  explicit Config(std::shared_ptr<Impl> impl);
  std::shared_ptr<Impl> impl_;
};

/// Splits an override "key.path=value" (`--set`, a scenario's `set:` list) at its first '=';
/// nothing when there is no '=' or no key. The value may be empty or hold more '='.
std::optional<std::pair<std::string, std::string>> parse_assignment(const std::string& text);

/// Applies overrides "key.path=value" in order: parse_assignment(), then Config::set() with
/// `origin` as the value's source. Throws ConfigError, at the first that has no '=' or cannot be
/// set, naming `origin` and the override. `tether run/check --set`, `tether sim --set` and
/// `--record-set`, and a scenario's `set:` list all go through here.
void apply_overrides(Config& config, const std::vector<std::string>& assignments, const std::string& origin = "<command line>");

}  // namespace tether
