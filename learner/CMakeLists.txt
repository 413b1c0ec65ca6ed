# Learner algorithms: MLP and DDPG critic (Eigen), Adam, the DDPG update, the
# CEM policy fit, network parameters <-> protobuf. No DDS in its link line.
# Eigen's own multithreading stays off: one core per learner.
add_library(attractor_learner STATIC
  adam.cc
  cem_fit.cc
  critic.cc
  ddpg_update.cc
  mlp.cc
  network_proto.cc
)
target_include_directories(attractor_learner PUBLIC ${PROJECT_SOURCE_DIR})
target_compile_definitions(attractor_learner PUBLIC EIGEN_DONT_PARALLELIZE)
target_link_libraries(attractor_learner PUBLIC attractor_proto Eigen3::Eigen
                      PRIVATE attractor_warnings)
