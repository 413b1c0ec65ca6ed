# The actor process of the distributed runtime: the DDS adapter around the
# rollout worker, and its executable. Links common/ only.
add_library(attractor_actor_process STATIC actor_process.cc)
target_link_libraries(attractor_actor_process PUBLIC attractor_rollout attractor_policy
                      attractor_basins attractor_dds PRIVATE attractor_warnings)
add_executable(attractor-actor main.cc)
target_link_libraries(attractor-actor PRIVATE attractor_actor_process attractor_cli
                      attractor_warnings)
