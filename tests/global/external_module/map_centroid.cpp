// global/map_centroid: the smallest global localizer there is, built out of tree: it answers
// the map's centroid (at a configurable yaw) for any scan, or the hint's position when a hint
// leaves the centroid outside its circle; its overlap is 0, so it is never a confident answer. Its only use is to show that a
// global localizer from elsewhere loads and runs through the host in place of bbs2d/bbs4d.
#include <tether/global_localizer.hpp>

#include <Eigen/Geometry>

namespace {

class MapCentroid : public tether::GlobalLocalizer {
 public:
  static tether::ParamTable parameters() {
    tether::ParamTable t;
    t.add_double("yaw", 0.0, "rad", "yaw of the one hypothesis").range(-4.0, 4.0);
    return t;
  }

  tether::Status configure(const tether::Config& params, const tether::ModuleContext&) override {
    try {
      yaw_ = params.get<double>("yaw");
    } catch (const tether::ConfigError& e) {
      return tether::Status::error(tether::Status::Code::kInvalidArgument, e.what());
    }
    return tether::Status::ok();
  }

  tether::Status set_map(const tether::PointCloud& map, const std::string&) override {
    if (map.empty()) return tether::Status::error(tether::Status::Code::kInsufficientData, "map_centroid: the map has no points");
    Eigen::Vector3d sum = Eigen::Vector3d::Zero();
    for (const Eigen::Vector3f& p : map.points) sum += p.cast<double>();
    centroid_ = sum / static_cast<double>(map.size());
    has_map_ = true;
    return tether::Status::ok();
  }

  tether::Status localize(const tether::PointCloud& scan, const tether::GlobalSearchHint& hint, std::size_t max_hypotheses,
                          std::vector<tether::PoseHypothesis>& ranked) override {
    ranked.clear();
    if (!has_map_) return tether::Status::error(tether::Status::Code::kInvalidArgument, "map_centroid: no map");
    if (scan.empty())
      return tether::Status::error(tether::Status::Code::kInsufficientData, "map_centroid: the scan has no points");
    if (max_hypotheses == 0) return tether::Status::ok();
    tether::PoseHypothesis h;
    h.T_world_imu.linear() = Eigen::AngleAxisd(yaw_, Eigen::Vector3d::UnitZ()).toRotationMatrix();
    h.T_world_imu.translation() = centroid_;
    if (hint.has_position && hint.radius > 0.0 && (centroid_ - hint.position).head<2>().norm() > hint.radius) {
      h.T_world_imu.translation() << hint.position.x(), hint.position.y(), centroid_.z();
    }
    ranked.push_back(h);
    return tether::Status::ok();
  }

 private:
  double yaw_ = 0.0;
  bool has_map_ = false;
  Eigen::Vector3d centroid_ = Eigen::Vector3d::Zero();
};

}  // namespace

TETHER_MODULE(tether::GlobalLocalizer, MapCentroid, "map_centroid", "0.0.1", "answers the map's centroid (out-of-tree example)")
