# The simulation core: systems, SUNDIALS integration, attractors, ground-truth
# labels, episodes, conversions to the protobuf schema. No DDS in its link line.
add_library(attractor_common STATIC
  atomic_file.cc
  attractors.cc
  config.cc
  constraints.cc
  duffing.cc
  episode.cc
  expression.cc
  integrator.cc
  per_state_rk.cc
  labeler.cc
  proto_convert.cc
  randomization.cc
  system_file.cc
  systems.cc
)
# The per-state integrator's flat loops over states vectorize only with -O3's
# cost model (GCC 12's -O2 refuses loops that need alias checks) and, for
# floor(), without trapping math (no code here reads FP exception flags). The
# right-hand sides it calls too, built-in Duffing and the file systems'
# bytecode: BM_EnvStep/1000 2.23M -> 2.65M control steps/s, BM_EnvStepFile/1000
# 2.0M -> 2.12M, the same results bit for bit.
set_source_files_properties(per_state_rk.cc duffing.cc expression.cc PROPERTIES COMPILE_OPTIONS
                            "$<$<NOT:$<CONFIG:Debug>>:-O3>;-fno-trapping-math")
target_include_directories(attractor_common PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(attractor_common
  PUBLIC attractor_proto SUNDIALS::arkode_shared SUNDIALS::cvode_shared SUNDIALS::nvecserial_shared
         SUNDIALS::sunnonlinsolfixedpoint_shared
  PRIVATE tomlplusplus::tomlplusplus attractor_warnings)

# The shared libraries every role builds on (README "Layout"), each a target
# with its own test folder under tests/common/.
add_subdirectory(policy)
add_subdirectory(rollout)
add_subdirectory(basins)
add_subdirectory(run)
add_subdirectory(cli)
add_subdirectory(dds)
