# The one DDS adapter library: the only project library that links Fast DDS
# (attractor_dds_types is its generated type support).
add_library(attractor_dds STATIC participant.cc topics.cc)
target_include_directories(attractor_dds PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(attractor_dds
  PUBLIC attractor_dds_types attractor_proto fastrtps
  PRIVATE OpenSSL::Crypto attractor_warnings)
