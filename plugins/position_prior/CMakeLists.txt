# The example factor plugin: a position prior from aux measurements (GNSS-like fixes).
tether_add_module(factor position_prior SOURCES position_prior.cpp)
