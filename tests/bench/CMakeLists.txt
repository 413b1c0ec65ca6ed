add_executable(attractor-bench attractor_bench.cc)
target_include_directories(attractor-bench PRIVATE ${PROJECT_SOURCE_DIR}/tests)
target_link_libraries(attractor-bench PRIVATE attractor_common attractor_evaluator attractor_learner attractor_dds benchmark::benchmark
                                              attractor_warnings)
