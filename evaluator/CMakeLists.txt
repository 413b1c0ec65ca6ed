# The evaluator's subcommands (attractors, label, episode, basins, export), plots and
# run reports, the evaluator process and the attractor-evaluator executable.
# Links common/ only.
# Policy export (`export`): ONNX models and C headers of a policy.
add_library(attractor_policy_export STATIC policy_export.cc)
target_link_libraries(attractor_policy_export PUBLIC attractor_policy
                      PRIVATE attractor_onnx_proto attractor_warnings)

add_library(attractor_evaluator STATIC attractor_sweep.cc basin_plot.cc commands.cc gnuplot.cc)
target_link_libraries(attractor_evaluator PUBLIC attractor_basin_build attractor_rollout
                      PRIVATE attractor_policy_export attractor_run nlohmann_json::nlohmann_json
                              attractor_warnings)

# Run reports: figures of a training run, and of a reproduction (many runs),
# which replay their saved policies.
add_library(attractor_report STATIC run_report.cc reproduction_report.cc)
target_link_libraries(attractor_report PUBLIC attractor_evaluator attractor_run attractor_policy
                      PRIVATE attractor_warnings)

# Robustness of a run's policies under model mismatch (`robustness`).
add_library(attractor_evaluator_robustness STATIC robustness.cc)
target_link_libraries(attractor_evaluator_robustness PUBLIC attractor_evaluator attractor_run attractor_policy
                      PRIVATE attractor_warnings)

# The evaluator process of the distributed runtime (DDS).
add_library(attractor_evaluator_dds STATIC eval_process.cc)
target_link_libraries(attractor_evaluator_dds PUBLIC attractor_report attractor_dds
                      PRIVATE attractor_warnings)

add_executable(attractor-evaluator main.cc)
target_link_libraries(attractor-evaluator PRIVATE attractor_evaluator_dds attractor_evaluator_robustness
                      attractor_cli
                      attractor_warnings)
