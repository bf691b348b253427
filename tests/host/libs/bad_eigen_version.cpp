// Declares an Eigen version that is not the host's (3.2.10).
#include <tether/preprocessor.hpp>

namespace {
void* create(char*, std::size_t) { return nullptr; }
void destroy(void*) {}
int describe(void*, char*, std::size_t) { return 0; }
}  // namespace

extern "C" TETHER_EXPORT const tether_module_descriptor* tether_module_entry(void) {
  static const tether_module_descriptor d = {TETHER_ABI_VERSION,
                                             TETHER_CXX_ABI_TAG,
                                             30210u,
                                             TETHER_EIGEN_MAX_ALIGN,
                                             TETHER_KIND_PREPROCESS,
                                             "bad_eigen_version",
                                             "0",
                                             "",
                                             &describe,
                                             &create,
                                             &destroy};
  return &d;
}
