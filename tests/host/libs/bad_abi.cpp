// Declares an ABI version from the future.
#include <tether/preprocessor.hpp>

namespace {
void* create(char*, std::size_t) { return nullptr; }
void destroy(void*) {}
int describe(void*, char*, std::size_t) { return 0; }
}  // namespace

extern "C" TETHER_EXPORT const tether_module_descriptor* tether_module_entry(void) {
  static const tether_module_descriptor d = {99u,
                                             TETHER_CXX_ABI_TAG,
                                             TETHER_EIGEN_VERSION,
                                             TETHER_EIGEN_MAX_ALIGN,
                                             TETHER_KIND_PREPROCESS,
                                             "bad_abi",
                                             "0",
                                             "",
                                             &describe,
                                             &create,
                                             &destroy};
  return &d;
}
