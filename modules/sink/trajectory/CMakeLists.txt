tether_add_module(sink trajectory SOURCES trajectory_sink.cpp)
