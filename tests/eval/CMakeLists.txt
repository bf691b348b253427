tether_add_test(eval_evo_test SOURCES eval_evo_test.cpp)
tether_add_test(eval_unit_test SOURCES eval_unit_test.cpp)
