// Declares the host's Eigen version with another static alignment (as -mavx would give).
#include <tether/preprocessor.hpp>

namespace {
void* create(char*, std::size_t) { return nullptr; }
void destroy(void*) {}
int describe(void*, char*, std::size_t) { return 0; }
}  // namespace

extern "C" TETHER_EXPORT const tether_module_descriptor* tether_module_entry(void) {
  static const tether_module_descriptor d = {TETHER_ABI_VERSION,
                                             TETHER_CXX_ABI_TAG,
                                             TETHER_EIGEN_VERSION,
                                             TETHER_EIGEN_MAX_ALIGN == 32u ? 16u : 32u,
                                             TETHER_KIND_PREPROCESS,
                                             "bad_eigen_align",
                                             "0",
                                             "",
                                             &describe,
                                             &create,
                                             &destroy};
  return &d;
}
