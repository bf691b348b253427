#include <tether/eval.hpp>
#include <gtest/gtest.h>
TEST(EvalUnit, Placeholder) {}
