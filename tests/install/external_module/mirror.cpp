// preprocess/mirror: an out-of-tree module (mirrors y), used by the install test.
#include <tether/preprocessor.hpp>

namespace {

class Mirror : public tether::Preprocessor {
 public:
  static tether::ParamTable parameters() {
    tether::ParamTable t;
    t.add_bool("enabled", true, "mirror the y axis");
    return t;
  }
  tether::Status configure(const tether::Config& params, const tether::ModuleContext&) override {
    enabled_ = params.get<bool>("enabled");
    return tether::Status::ok();
  }
  tether::Status process(tether::PointCloud& cloud, const tether::PreprocessContext&) override {
    if (enabled_) {
      for (auto& p : cloud.points) p.y() = -p.y();
    }
    return tether::Status::ok();
  }

 private:
  bool enabled_ = true;
};

}  // namespace

TETHER_MODULE(tether::Preprocessor, Mirror, "mirror", "0.0.1", "mirrors the y axis (out-of-tree example)")
