# Learner algorithms: the DDPG critic, Adam, the DDPG update, the CEM policy
# fit, the CEM and DDPG learners, checkpoints, the replay buffer and the
# in-process trainer. No DDS in its link line; links common/ only.
add_library(attractor_learner STATIC
  adam.cc
  cem.cc
  cem_fit.cc
  checkpoint.cc
  critic.cc
  critic_proto.cc
  ddpg.cc
  ddpg_update.cc
  replay_buffer.cc
  trainer.cc
)
target_link_libraries(attractor_learner PUBLIC attractor_policy attractor_rollout attractor_basins
                      attractor_run PRIVATE attractor_warnings)
# -O3 for the network code, as common/policy/CMakeLists.txt says why.
set_source_files_properties(adam.cc cem_fit.cc critic.cc ddpg_update.cc PROPERTIES COMPILE_OPTIONS
                            "$<$<NOT:$<CONFIG:Debug>>:-O3>")

# The distributed learner: the trainer's loop with actors over DDS.
add_library(attractor_learner_dds STATIC dds_trainer.cc)
target_link_libraries(attractor_learner_dds PUBLIC attractor_learner attractor_dds
                      PRIVATE attractor_warnings)

# The command line (learner_cli.h): the executable and the Python module's train().
add_library(attractor_learner_cli STATIC learner_cli.cc)
target_link_libraries(attractor_learner_cli PUBLIC attractor_learner_dds attractor_basin_build attractor_cli
                      PRIVATE attractor_warnings)

add_executable(attractor-learner main.cc)
target_link_libraries(attractor-learner PRIVATE attractor_learner_cli attractor_warnings)
