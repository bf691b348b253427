tether_add_module(preprocess crop SOURCES crop.cpp)
