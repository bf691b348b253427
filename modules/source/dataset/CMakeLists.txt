tether_add_module(source dataset SOURCES dataset_source.cpp)
