# Rollouts: the batched rollout worker, exploration noise, transitions and the
# evaluation of a policy (success and verified success), the vector environment.
add_library(attractor_rollout STATIC rollout.cc evaluation.cc vector_env.cc)
target_link_libraries(attractor_rollout PUBLIC attractor_common attractor_policy
                      PRIVATE attractor_warnings)
