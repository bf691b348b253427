// preprocess/crop: keeps points by range from the IMU origin and, optionally, by an axis-aligned box.
#include <tether/preprocessor.hpp>
#include <tether/settings_table.hpp>

#include <limits>

namespace tether {
namespace {

/// Parameters of preprocess/crop.
struct CropSettings {
  double min_range = 0.0;                            ///< [m] drop points closer than this (the robot itself)
  double max_range = 1000.0;                         ///< [m] drop points farther than this
  std::string box = "none";                          ///< none | keep_inside | remove_inside
  std::vector<double> box_min = {-1.0, -1.0, -1.0};  ///< [m] box corner, IMU frame
  std::vector<double> box_max = {1.0, 1.0, 1.0};     ///< [m] box corner, IMU frame
};

class Crop : public Preprocessor {
 public:
  static const SettingsTable<CropSettings>& settings_table() {
    using S = CropSettings;
    static const SettingsTable<S> table = [] {
      SettingsTable<S> t;
      t.add("min_range", "m", "drop points closer than this to the IMU origin", &S::min_range).at_least(0.0);
      t.add("max_range", "m", "drop points farther than this", &S::max_range).at_least(0.0);
      t.add_enum("box", {"none", "keep_inside", "remove_inside"}, "what to do with the box", &S::box);
      t.add("box_min", "m", "box corner [x, y, z] in the IMU frame", &S::box_min).size(3);
      t.add("box_max", "m", "box corner [x, y, z] in the IMU frame", &S::box_max).size(3);
      return t;
    }();
    return table;
  }

  Status configure(const Config& params, const ModuleContext&) override {
    if (Status s = settings_table().read(params, s_); !s) return s;
    if (s_.max_range <= s_.min_range) {
      return Status::error(Status::Code::kInvalidArgument,
                           params["max_range"].location().to_string() + ": must be larger than min_range");
    }
    for (int k = 0; k < 3; ++k) {
      if (s_.box_max[k] <= s_.box_min[k]) {
        return Status::error(Status::Code::kInvalidArgument,
                             params["box_max"].location().to_string() + ": every coordinate must exceed box_min's");
      }
    }
    min_sq_ = static_cast<float>(s_.min_range * s_.min_range);
    max_sq_ = static_cast<float>(s_.max_range * s_.max_range);
    lo_ = Eigen::Vector3d(s_.box_min[0], s_.box_min[1], s_.box_min[2]).cast<float>();
    hi_ = Eigen::Vector3d(s_.box_max[0], s_.box_max[1], s_.box_max[2]).cast<float>();
    mode_ = s_.box == "keep_inside" ? 1 : s_.box == "remove_inside" ? 2 : 0;
    return Status::ok();
  }

  Status process(PointCloud& cloud, const PreprocessContext&) override {
    // Compacts every channel in place, keeping the original order.
    std::size_t kept = 0;
    for (std::size_t i = 0; i < cloud.size(); ++i) {
      const Eigen::Vector3f& p = cloud.points[i];
      const float r2 = p.squaredNorm();
      bool keep = r2 >= min_sq_ && r2 <= max_sq_;
      if (keep && mode_ != 0) {
        const bool inside = (p.array() >= lo_.array()).all() && (p.array() <= hi_.array()).all();
        keep = mode_ == 1 ? inside : !inside;
      }
      if (!keep) continue;
      if (kept != i) {
        cloud.points[kept] = p;
        if (cloud.has_times()) cloud.times[kept] = cloud.times[i];
        if (cloud.has_intensities()) cloud.intensities[kept] = cloud.intensities[i];
        if (cloud.has_rings()) cloud.rings[kept] = cloud.rings[i];
      }
      ++kept;
    }
    cloud.points.resize(kept);
    if (cloud.has_times()) cloud.times.resize(kept);
    if (cloud.has_intensities()) cloud.intensities.resize(kept);
    if (cloud.has_rings()) cloud.rings.resize(kept);
    return Status::ok();
  }

 private:
  CropSettings s_;
  float min_sq_ = 0.0f, max_sq_ = std::numeric_limits<float>::max();
  Eigen::Vector3f lo_, hi_;
  int mode_ = 0;
};

}  // namespace
}  // namespace tether

TETHER_MODULE(tether::Preprocessor, tether::Crop, "crop", "0.1.0", "keeps points by range and by an axis-aligned box")
