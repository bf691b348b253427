// A well-formed module that counts its live objects, for lifetime tests.
#include <tether/preprocessor.hpp>

namespace {

int g_live_objects = 0;

class CountingPreprocessor : public tether::Preprocessor {
 public:
  CountingPreprocessor() { ++g_live_objects; }
  ~CountingPreprocessor() override { --g_live_objects; }
  static tether::ParamTable parameters() {
    tether::ParamTable t;
    t.add_double("scale", 1.0, "", "multiplies every coordinate").range(0.0, 10.0);
    return t;
  }
  tether::Status configure(const tether::Config& params, const tether::ModuleContext&) override {
    scale_ = params.get<float>("scale");
    return tether::Status::ok();
  }
  tether::Status process(tether::PointCloud& cloud, const tether::PreprocessContext&) override {
    for (auto& p : cloud.points) p *= scale_;
    return tether::Status::ok();
  }

 private:
  float scale_ = 1.0f;
};

}  // namespace

extern "C" TETHER_EXPORT int tether_test_live_objects() { return g_live_objects; }

TETHER_MODULE(tether::Preprocessor, CountingPreprocessor, "counting", "1.2.3", "test module that counts its objects")
