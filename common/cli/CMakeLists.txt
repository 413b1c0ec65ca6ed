# Command-line pieces every executable shares: the system, integrator and
# noise flags (CLI11, header-only) and RunMain (signals and exit codes).
add_library(attractor_cli STATIC run_main.cc)
target_link_libraries(attractor_cli PUBLIC attractor_common attractor_rollout CLI11::CLI11
                      PRIVATE attractor_warnings)
