// preprocess/intensity_filter: the template module. Keeps the points whose intensity lies in
// [min_intensity, max_intensity]; a cloud without intensities passes unchanged, with one warning.
//
// A module is a class deriving from one interface of the SDK (here tether::Preprocessor, see
// tether/preprocessor.hpp), with
//  - a settings struct: one member per parameter, its default as the member initializer;
//  - a SettingsTable of that struct (tether/settings_table.hpp), built once: each entry names the
//    key, unit, doc and range of one parameter and the member it fills; the default comes from
//    the struct. The class's static settings_table() returns it, and TETHER_MODULE finds it
//    there: the pipeline checks a user's YAML against its ParamTable (`tether check` names the file, line and key of a mistake) and `tether
//    modules` prints it;
//  - configure(): settings_table().read(params, s) checks the section against the same table
//    and fills every member (no params.get<> by hand, no range checks the table already has);
//    then it returns an error Status for what the table cannot express (one key against another);
//  - the interface's work function, here process(): in place, on the pipeline thread.
// TETHER_MODULE at the end exports it under a name, version and one-line description.
#include <tether/log.hpp>
#include <tether/preprocessor.hpp>
#include <tether/settings_table.hpp>

#include <cstddef>

namespace {

using tether::Status;

/// Parameters of preprocess/intensity_filter: each default is written here, and only here.
struct IntensityFilterSettings {
  double min_intensity = 0.0;  ///< points with a lower intensity are dropped
  double max_intensity = 1e9;  ///< points with a higher intensity are dropped
};

class IntensityFilter : public tether::Preprocessor {
 public:
  // The parameters, each bound to the member it fills. Built once (a function-local static).
  static const tether::SettingsTable<IntensityFilterSettings>& settings_table() {
    using S = IntensityFilterSettings;
    static const tether::SettingsTable<S> table = [] {
      tether::SettingsTable<S> t;
      t.add("min_intensity", "", "points with a lower intensity are dropped", &S::min_intensity).range(-1e9, 1e9);
      t.add("max_intensity", "", "points with a higher intensity are dropped", &S::max_intensity).range(-1e9, 1e9);
      return t;
    }();
    return table;
  }

  Status configure(const tether::Config& params, const tether::ModuleContext&) override {
    // Unknown keys, types and ranges: checked by the table, with the file, line and key.
    if (Status read = settings_table().read(params, s_); !read) return read;
    // What the table cannot express: one key against another.
    if (s_.min_intensity > s_.max_intensity) {
      return Status::error(Status::Code::kInvalidArgument, params["min_intensity"].location().to_string() + ": min_intensity " +
                                                               std::to_string(s_.min_intensity) + " is above max_intensity " +
                                                               std::to_string(s_.max_intensity));
    }
    return Status::ok();
  }

  Status process(tether::PointCloud& cloud, const tether::PreprocessContext&) override {
    if (!cloud.has_intensities()) {
      if (!warned_) spdlog::warn("intensity_filter: the cloud has no intensities; points pass unchanged");
      warned_ = true;
      return Status::ok();
    }
    // Compact every per-point field in step, so that times, rings and intensities stay with
    // their points.
    std::size_t kept = 0;
    for (std::size_t i = 0; i < cloud.size(); ++i) {
      const float v = cloud.intensities[i];
      if (v < s_.min_intensity || v > s_.max_intensity) continue;
      cloud.points[kept] = cloud.points[i];
      cloud.intensities[kept] = v;
      if (cloud.has_times()) cloud.times[kept] = cloud.times[i];
      if (cloud.has_rings()) cloud.rings[kept] = cloud.rings[i];
      ++kept;
    }
    cloud.points.resize(kept);
    cloud.intensities.resize(kept);
    if (cloud.has_times()) cloud.times.resize(kept);
    if (cloud.has_rings()) cloud.rings.resize(kept);
    return Status::ok();
  }

 private:
  IntensityFilterSettings s_;
  bool warned_ = false;
};

}  // namespace

TETHER_MODULE(tether::Preprocessor, IntensityFilter, "intensity_filter", "0.1.0",
              "keeps points whose intensity is in [min_intensity, max_intensity] (template module)")
