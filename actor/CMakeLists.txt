# Rollout workers (DDS-free). The attractor-actor executable arrives with the
# distributed runtime.
add_library(attractor_actor STATIC rollout.cc)
target_link_libraries(attractor_actor PUBLIC attractor_common PRIVATE attractor_warnings)
