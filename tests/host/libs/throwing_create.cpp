// A module whose constructor throws: the exception must stop at the C boundary.
#include <tether/preprocessor.hpp>

#include <stdexcept>

namespace {

class Throwing : public tether::Preprocessor {
 public:
  Throwing() { throw std::runtime_error("cannot open /dev/imaginary"); }
  static tether::ParamTable parameters() { return {}; }
  tether::Status configure(const tether::Config&, const tether::ModuleContext&) override { return tether::Status::ok(); }
  tether::Status process(tether::PointCloud&, const tether::PreprocessContext&) override { return tether::Status::ok(); }
};

}  // namespace

TETHER_MODULE(tether::Preprocessor, Throwing, "throwing", "0.0.1", "constructor throws")
