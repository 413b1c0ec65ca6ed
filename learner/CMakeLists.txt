# Learner algorithms: MLP and DDPG critic (Eigen), Adam, the DDPG update, the
# CEM policy fit, network parameters <-> protobuf, the CEM and DDPG learners,
# the replay buffer and the in-process trainer. No DDS in its link line.
# Eigen's own multithreading stays off: one core per learner.
add_library(attractor_learner STATIC
  adam.cc
  basin_source.cc
  cem.cc
  checkpoint.cc
  cem_fit.cc
  critic.cc
  ddpg.cc
  ddpg_update.cc
  mlp.cc
  mlp_policy.cc
  network_proto.cc
  replay_buffer.cc
  trainer.cc
)
target_include_directories(attractor_learner PUBLIC ${PROJECT_SOURCE_DIR})
target_compile_definitions(attractor_learner PUBLIC EIGEN_DONT_PARALLELIZE)
target_link_libraries(attractor_learner PUBLIC attractor_proto attractor_actor attractor_evaluator
                      Eigen3::Eigen PRIVATE attractor_warnings)

# The distributed learner: the trainer's loop with actors over DDS.
add_library(attractor_learner_dds STATIC dds_trainer.cc)
target_link_libraries(attractor_learner_dds PUBLIC attractor_learner attractor_dds
                      PRIVATE attractor_warnings)

add_executable(attractor-learner main.cc)
target_link_libraries(attractor-learner PRIVATE attractor_learner_dds CLI11::CLI11
                      attractor_warnings)
