# Rollout workers (DDS-free).
add_library(attractor_actor STATIC rollout.cc)
target_link_libraries(attractor_actor PUBLIC attractor_common PRIVATE attractor_warnings)

# The actor process of the distributed runtime (DDS adapter around the
# rollout worker) and its executable; it uses the learner library for
# MlpPolicy and network parameters.
add_library(attractor_actor_process STATIC actor_process.cc)
target_link_libraries(attractor_actor_process PUBLIC attractor_actor attractor_learner
                      attractor_dds PRIVATE attractor_warnings)
add_executable(attractor-actor main.cc)
target_link_libraries(attractor-actor PRIVATE attractor_actor_process CLI11::CLI11
                      attractor_warnings)
