# Policy networks (inference): scalar type, dense layers, the MLP, the
# observation-scaled MlpPolicy and network parameters <-> protobuf. Eigen's
# own multithreading stays off: one core per process role.
add_library(attractor_policy STATIC mlp.cc mlp_policy.cc network_proto.cc)
target_compile_definitions(attractor_policy PUBLIC EIGEN_DONT_PARALLELIZE)
# The networks' elementwise loops (activations and their derivatives, Adam)
# vectorize only at -O3 (GCC 12's -O2 cost model refuses loops that need an
# epilogue): BM_DdpgUpdate<float> 3.5k -> 5.15k updates/s, BM_CemFit<float>
# 8.1 -> 4.9 ms, with the same results bit for bit (no -ffast-math). The
# learner's network sources do the same (learner/CMakeLists.txt).
set_source_files_properties(mlp.cc PROPERTIES COMPILE_OPTIONS "$<$<NOT:$<CONFIG:Debug>>:-O3>")
target_link_libraries(attractor_policy PUBLIC attractor_common Eigen3::Eigen
                      PRIVATE attractor_warnings)
