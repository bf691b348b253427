# source/ouster: Ouster captures (pcap/pcapng + metadata JSON) without the Ouster SDK. The
# decoding is a static library of its own so that tests/ouster can check it against the SDK's
# digests; the module links it in.
add_library(tether_ouster_decode STATIC pcap_reader.cpp ouster_metadata.cpp ouster_packets.cpp)
tether_target_options(tether_ouster_decode)
target_include_directories(tether_ouster_decode PUBLIC "${CMAKE_CURRENT_SOURCE_DIR}")
target_link_libraries(tether_ouster_decode PUBLIC tether::sdk)
set_target_properties(tether_ouster_decode PROPERTIES POSITION_INDEPENDENT_CODE ON
  CXX_VISIBILITY_PRESET hidden VISIBILITY_INLINES_HIDDEN ON)

tether_add_module(source ouster SOURCES ouster_source.cpp LIBRARIES tether_ouster_decode)
