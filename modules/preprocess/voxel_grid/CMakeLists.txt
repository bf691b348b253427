tether_add_module(preprocess voxel_grid SOURCES voxel_grid.cpp)
