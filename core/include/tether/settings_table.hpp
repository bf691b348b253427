// A parameter table bound to the settings struct it fills. Each entry names the member it sets
// (a chain of member pointers, outermost first) and takes its default from a default-built
// struct, so that a parameter's key, type, unit, range, doc and default are written once:
//
//   struct Settings {
//     double leaf = 0.25;  ///< [m]
//     struct Knn { int k = 10; } knn;
//   };
//   SettingsTable<Settings> t;
//   t.add("leaf", "m", "voxel edge", &Settings::leaf).range(0.001, 100.0);
//   t.add("knn.k", "", "neighbours", &Settings::knn, &Settings::Knn::k).range(1, 64);
//   t.table();                                 // the ParamTable: `tether check`, `tether modules`
//   Result<Settings> s = t.read(params);       // checks the section, then fills every member
//
// A module returns its table from a static `settings_table()` (TETHER_MODULE takes the ParamTable
// from there) and read()s its settings in configure().
#pragma once

#include <tether/config.hpp>
#include <tether/params.hpp>
#include <tether/status.hpp>

#include <cstdint>
#include <functional>
#include <limits>
#include <string>
#include <type_traits>
#include <utility>
#include <vector>

namespace tether {

namespace settings_detail {

/// The member of `s` that `members` lead to, outermost first.
template <class S, class... Members>
constexpr auto& member(S& s, Members... members) {
  return (s.*....*members);
}

/// The node at a dotted key ("imu.acc_noise") below `node`; undefined when a part is absent.
inline Config child(const Config& node, const std::string& dotted) {
  Config at = node;
  std::size_t begin = 0;
  while (true) {
    const std::size_t dot = dotted.find('.', begin);
    const std::string part = dotted.substr(begin, dot == std::string::npos ? std::string::npos : dot - begin);
    if (!at.is_map() || !at.has(part)) return at[part];
    at = at[part];
    if (dot == std::string::npos) return at;
    begin = dot + 1;
  }
}

template <class T>
inline constexpr bool kIsInteger = std::is_integral_v<T> && !std::is_same_v<T, bool>;

}  // namespace settings_detail

template <class S>
class SettingsTable {
 public:
  /// Every parameter's default comes from `defaults`.
  explicit SettingsTable(S defaults = S{}) : defaults_(std::move(defaults)) {}

  /// A parameter of the member's type: bool, an integer, a floating-point number, std::string,
  /// std::vector<double>, std::vector<int> (a list of numbers that must be whole) or
  /// std::vector<std::string>. Integers are range-checked against their type as well as against
  /// range().
  template <class... Members>
  ParamTable::Ref add(const std::string& key, const std::string& unit, const std::string& doc, Members... members) {
    using T = std::remove_reference_t<decltype(settings_detail::member(std::declval<S&>(), members...))>;
    const T& fallback = settings_detail::member(defaults_, members...);
    bind_default(members...);
    readers_.push_back([members...](const Config& node, S& out) {
      auto& target = settings_detail::member(out, members...);
      if constexpr (settings_detail::kIsInteger<T>) {
        const long long value = node.as<long long>();
        // The upper bound is compared unsigned (T may be wider than long long's positive half),
        // and only for positive values: a negative one cast to unsigned would pass for huge.
        if (value < static_cast<long long>(std::numeric_limits<T>::min()) ||
            (value > 0 &&
             static_cast<unsigned long long>(value) > static_cast<unsigned long long>(std::numeric_limits<T>::max()))) {
          throw ConfigError(node.location(), "out of range for this parameter: " + node.scalar());
        }
        target = static_cast<T>(value);
      } else {
        target = node.as<T>();
      }
    });
    if constexpr (std::is_same_v<T, bool>) {
      return table_.add_bool(key, fallback, doc);
    } else if constexpr (settings_detail::kIsInteger<T>) {
      return table_.add_int(key, static_cast<long long>(fallback), unit, doc);
    } else if constexpr (std::is_floating_point_v<T>) {
      return table_.add_double(key, static_cast<double>(fallback), unit, doc);
    } else if constexpr (std::is_same_v<T, std::string>) {
      return table_.add_string(key, fallback, doc);
    } else if constexpr (std::is_same_v<T, std::vector<double>>) {
      return table_.add_double_list(key, fallback, unit, doc);
    } else if constexpr (std::is_same_v<T, std::vector<int>>) {
      return table_.add_double_list(key, std::vector<double>(fallback.begin(), fallback.end()), unit, doc);
    } else {
      static_assert(std::is_same_v<T, std::vector<std::string>>, "SettingsTable::add: unsupported member type");
      return table_.add_string_list(key, fallback, doc);
    }
  }

  /// A parameter chosen from `choices`, each a YAML word and the member's value it stands for.
  template <class E, class... Members>
  ParamTable::Ref add_enum(const std::string& key, std::vector<std::pair<std::string, E>> choices, const std::string& doc,
                           Members... members) {
    const E& fallback = settings_detail::member(defaults_, members...);
    std::vector<std::string> words;
    std::string fallback_word;
    for (const auto& [word, value] : choices) {
      words.push_back(word);
      if (value == fallback) fallback_word = word;
    }
    bind_default(members...);
    readers_.push_back([choices, members...](const Config& node, S& out) {
      const std::string word = node.as<std::string>();
      for (const auto& [name, value] : choices) {
        if (name == word) {
          settings_detail::member(out, members...) = value;
          return;
        }
      }
      throw ConfigError(node.location(), "'" + word + "' is not a choice");  // validate() said which ones
    });
    return table_.add_enum(key, fallback_word, std::move(words), doc);
  }

  /// A std::string member chosen from `choices` (the module keeps the word itself).
  template <class... Members>
  ParamTable::Ref add_enum(const std::string& key, const std::vector<std::string>& choices, const std::string& doc,
                           Members... members) {
    static_assert(
        std::is_same_v<
            std::remove_cv_t<std::remove_reference_t<decltype(settings_detail::member(std::declval<S&>(), members...))>>,
            std::string>,
        "SettingsTable::add_enum: list the member's values with the words that stand for them");
    std::vector<std::pair<std::string, std::string>> pairs;
    for (const std::string& word : choices) pairs.emplace_back(word, word);
    return add_enum(key, std::move(pairs), doc, members...);
  }

  /// A parameter of any YAML (kAny), bound to no member: the module reads it from the section
  /// itself. read() checks only that it is there when required().
  ParamTable::Ref add_any(const std::string& key, const std::string& doc) {
    readers_.push_back([](const Config&, S&) {});
    resetters_.push_back([](const S&, S&) {});
    return table_.add_any(key, doc);
  }

  /// An input file or folder (a std::string member), resolved against the folder of the file
  /// it was written in; it must exist when given.
  template <class... Members>
  ParamTable::Ref add_input_path(const std::string& key, const std::string& doc, Members... members) {
    add_path_reader(members...);
    return table_.add_input_path(key, settings_detail::member(defaults_, members...), doc);
  }

  /// A file to be written (a std::string member), resolved like an input path.
  template <class... Members>
  ParamTable::Ref add_output_path(const std::string& key, const std::string& doc, Members... members) {
    add_path_reader(members...);
    return table_.add_output_path(key, settings_detail::member(defaults_, members...), doc);
  }

  /// A file to be written (a std::string member), kept as written: for a module that places a
  /// relative path itself (a sink, in the run's output folder).
  template <class... Members>
  ParamTable::Ref add_output_path_as_written(const std::string& key, const std::string& doc, Members... members) {
    bind_default(members...);
    readers_.push_back(
        [members...](const Config& node, S& out) { settings_detail::member(out, members...) = node.as<std::string>(); });
    return table_.add_output_path(key, settings_detail::member(defaults_, members...), doc);
  }

  /// What `tether check` validates against and `tether modules` prints.
  const ParamTable& table() const { return table_; }
  const S& defaults() const { return defaults_; }

  /// What read() lets a section carry besides its parameters: a module instance's `module:`,
  /// `plugin:` and `name:`.
  static ValidationOptions instance_keys() {
    ValidationOptions options;
    options.reserved_keys = {"module", "plugin", "name"};
    return options;
  }

  /// Checks `node` (a map of this table's keys; absent or null for all defaults) and fills every
  /// bound member of `out`, from the node or from its default. The error names the file, line and
  /// key of every problem, one a line.
  Status read(const Config& node, S& out, const ValidationOptions& options = instance_keys()) const {
    if (node.is_defined() && node.kind() != Config::Kind::kNull) {
      if (!node.is_map()) {
        return Status::error(Status::Code::kInvalidArgument, node.location().to_string() + ": expected a map of parameters");
      }
      std::vector<Diagnostic> problems;
      validate(node, table_, options, problems);
      if (!problems.empty()) {
        std::string message;
        for (const Diagnostic& d : problems) message += (message.empty() ? "" : "\n") + d.to_string();
        return Status::error(Status::Code::kInvalidArgument, message);
      }
    }
    const bool given = node.is_map();
    try {
      for (std::size_t i = 0; i < readers_.size(); ++i) {
        if (!given) {
          defaults_reader(i, out);
          continue;
        }
        const Config value = settings_detail::child(node, table_.specs()[i].name);
        if (value.is_defined() && value.kind() != Config::Kind::kNull) {
          readers_[i](value, out);
        } else {
          defaults_reader(i, out);
        }
      }
    } catch (const ConfigError& e) {
      return Status::error(Status::Code::kInvalidArgument, e.what());
    }
    return Status::ok();
  }

  /// read() into a copy of the defaults.
  Result<S> read(const Config& node, const ValidationOptions& options = instance_keys()) const {
    S out = defaults_;
    if (Status s = read(node, out, options); !s) return s;
    return out;
  }

 private:
  template <class... Members>
  void add_path_reader(Members... members) {
    bind_default(members...);
    readers_.push_back([members...](const Config& node, S& out) {
      const std::string path = node.as<std::string>();
      settings_detail::member(out, members...) = node.resolve_path(path);
    });
  }

  // How entry i's member gets its default, when the node does not give it.
  template <class... Members>
  void bind_default(Members... members) {
    resetters_.push_back([members...](const S& from, S& to) {
      settings_detail::member(to, members...) = settings_detail::member(from, members...);
    });
  }
  void defaults_reader(std::size_t i, S& out) const { resetters_[i](defaults_, out); }

  S defaults_;
  ParamTable table_;
  std::vector<std::function<void(const Config&, S&)>> readers_;
  std::vector<std::function<void(const S&, S&)>> resetters_;
};

}  // namespace tether
