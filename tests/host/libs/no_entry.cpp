// A shared library that is not a tether module: no entry point.
extern "C" __attribute__((visibility("default"))) int some_unrelated_function() { return 7; }
