# Policy networks (inference): scalar type, dense layers, the MLP, the
# observation-scaled MlpPolicy and network parameters <-> protobuf. Eigen's
# own multithreading stays off: one core per process role.
add_library(attractor_policy STATIC mlp.cc mlp_policy.cc network_proto.cc)
target_compile_definitions(attractor_policy PUBLIC EIGEN_DONT_PARALLELIZE)
target_link_libraries(attractor_policy PUBLIC attractor_common Eigen3::Eigen
                      PRIVATE attractor_warnings)
