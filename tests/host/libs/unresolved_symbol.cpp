// References a function that nothing defines; dlopen(RTLD_NOW) must refuse it.
#include <tether/preprocessor.hpp>

extern "C" int tether_test_function_that_does_not_exist(int);

namespace {
void* create(char*, std::size_t) {
  return reinterpret_cast<void*>(static_cast<std::intptr_t>(tether_test_function_that_does_not_exist(1)));
}
void destroy(void*) {}
int describe(void*, char*, std::size_t) { return 0; }
}  // namespace

extern "C" TETHER_EXPORT const tether_module_descriptor* tether_module_entry(void) {
  static const tether_module_descriptor d = {TETHER_ABI_VERSION,
                                             TETHER_CXX_ABI_TAG,
                                             TETHER_EIGEN_VERSION,
                                             TETHER_EIGEN_MAX_ALIGN,
                                             TETHER_KIND_PREPROCESS,
                                             "unresolved",
                                             "0",
                                             "",
                                             &describe,
                                             &create,
                                             &destroy};
  return &d;
}
