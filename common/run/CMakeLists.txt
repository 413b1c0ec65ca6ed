# The run directory: config.toml, eval.csv, summary.json, policy files,
# dds.json, evaluator.json; JSON through nlohmann-json.
add_library(attractor_run STATIC run_dir.cc)
target_link_libraries(attractor_run PUBLIC attractor_common attractor_policy attractor_rollout
                      PRIVATE nlohmann_json::nlohmann_json tomlplusplus::tomlplusplus
                              attractor_warnings)
