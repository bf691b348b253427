// preprocess/intensity_filter: the template module. Keeps the points whose intensity lies in
// [min_intensity, max_intensity]; a cloud without intensities passes unchanged, with one warning.
//
// A module is a class deriving from one interface of the SDK (here tether::Preprocessor, see
// tether/preprocessor.hpp), with
//  - a static parameters() table: every key, its default, unit and range. The pipeline checks
//    a user's YAML against it (`tether check` names the file, line and key of a mistake) and
//    fills in the defaults before configure() sees it;
//  - configure(): reads the checked parameters; returns an error Status for what the table
//    cannot express (one key against another);
//  - the interface's work function, here process(): in place, on the pipeline thread.
// TETHER_MODULE at the end exports it under a name, version and one-line description.
#include <tether/log.hpp>
#include <tether/preprocessor.hpp>

#include <cstddef>

namespace {

using tether::Status;

class IntensityFilter : public tether::Preprocessor {
 public:
  static tether::ParamTable parameters() {
    tether::ParamTable t;
    t.add_double("min_intensity", 0.0, "", "points with a lower intensity are dropped").range(-1e9, 1e9);
    t.add_double("max_intensity", 1e9, "", "points with a higher intensity are dropped").range(-1e9, 1e9);
    return t;
  }

  Status configure(const tether::Config& params, const tether::ModuleContext&) override {
    min_ = params.get<double>("min_intensity");
    max_ = params.get<double>("max_intensity");
    if (min_ > max_) {
      return Status::error(Status::Code::kInvalidArgument,
                           "min_intensity " + std::to_string(min_) + " is above max_intensity " + std::to_string(max_));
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
      if (v < min_ || v > max_) continue;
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
  double min_ = 0.0, max_ = 1e9;
  bool warned_ = false;
};

}  // namespace

TETHER_MODULE(tether::Preprocessor, IntensityFilter, "intensity_filter", "0.1.0",
              "keeps points whose intensity is in [min_intensity, max_intensity] (template module)")
