# Shell-level tests of the basins subcommands (basins_cli_test.sh), below.

# The evaluator process's choice of what to evaluate next (pure logic).
add_executable(eval_process_test eval_process_test.cc)
target_link_libraries(eval_process_test PRIVATE attractor_evaluator_dds GTest::gtest_main
                                                attractor_warnings)
gtest_discover_tests(eval_process_test TEST_PREFIX "evaluator." PROPERTIES TIMEOUT 60)

set(basins_cli_cases
  grid_one grid_zero grid_not_number grid_too_large grid_too_many_labels grid_wrong_axes unknown_classifier
  unwritable_dir out_is_directory domain_unknown build_check_classify interrupt_resume
  partial_mismatch check_other_param check_corrupted check_truncated check_missing
  classify_wrong_count help_basins refine_bad svm_bad_gamma
  svm_build_check_classify plot_png adaptive_build_info_check adaptive_interrupt_resume
  adaptive_bad_max_labels adaptive_bad_target adaptive_bad_method info_corrupted)
foreach(case IN LISTS basins_cli_cases)
  add_test(NAME evaluator.basins_cli.${case}
           COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/basins_cli_test.sh
                   $<TARGET_FILE:attractor-evaluator> ${case})
  set_tests_properties(evaluator.basins_cli.${case} PROPERTIES TIMEOUT 60)
endforeach()

# `attractor-evaluator reproduction` on real tiny training runs: the learner
# makes them against the basin model fixture of tests/learner (basins.pb).
set(reproduction_cli_cases end_to_end one_algorithm truncated_eval bad_config)
set(reproduction_cli_cases_no_model missing_dir empty_dir)
foreach(case IN LISTS reproduction_cli_cases reproduction_cli_cases_no_model)
  add_test(NAME evaluator.reproduction_cli.${case}
           COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/reproduction_cli_test.sh
                   $<TARGET_FILE:attractor-evaluator> $<TARGET_FILE:attractor-learner>
                   ${CMAKE_BINARY_DIR}/tests/learner/basins.pb ${case})
  set_tests_properties(evaluator.reproduction_cli.${case} PROPERTIES TIMEOUT 60)
endforeach()
foreach(case IN LISTS reproduction_cli_cases)
  set_tests_properties(evaluator.reproduction_cli.${case} PROPERTIES FIXTURES_REQUIRED basin_model)
endforeach()

# The evaluator process's loop on the fakes of tests/fakes (no DDS).
add_executable(evaluator_loop_test evaluator_loop_test.cc)
target_include_directories(evaluator_loop_test PRIVATE ${PROJECT_SOURCE_DIR}/tests)
target_link_libraries(evaluator_loop_test PRIVATE attractor_evaluator_dds GTest::gtest_main
                                                  nlohmann_json::nlohmann_json attractor_warnings)
gtest_discover_tests(evaluator_loop_test TEST_PREFIX "evaluator." PROPERTIES TIMEOUT 120)

# Matching attractors across the values of `attractors --sweep` and naming the
# branches (pure logic).
add_executable(attractor_sweep_test attractor_sweep_test.cc)
target_link_libraries(attractor_sweep_test PRIVATE attractor_evaluator GTest::gtest_main
                                                   attractor_warnings)
gtest_discover_tests(attractor_sweep_test TEST_PREFIX "evaluator." PROPERTIES TIMEOUT 60)

# `robustness` (evaluator/robustness.h): its conditions and attractor matching
# (pure logic), then the command on a short real run (robustness_cli_test.sh).
add_executable(robustness_test robustness_test.cc)
target_link_libraries(robustness_test PRIVATE attractor_evaluator_robustness GTest::gtest_main
                                              attractor_warnings)
gtest_discover_tests(robustness_test TEST_PREFIX "evaluator." PROPERTIES TIMEOUT 60)
foreach(case duffing bad_input)
  add_test(NAME evaluator.robustness_cli.${case}
           COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/robustness_cli_test.sh
                   $<TARGET_FILE:attractor-evaluator> $<TARGET_FILE:attractor-learner>
                   ${CMAKE_BINARY_DIR}/tests/learner/basins.pb ${case})
  set_tests_properties(evaluator.robustness_cli.${case}
                       PROPERTIES FIXTURES_REQUIRED basin_model TIMEOUT 120)
endforeach()

# Shell-level tests of `attractors --sweep` (sweep_cli_test.sh): a small Duffing
# sweep along gamma (SA alone, then SA and LA), a system file, bad input.
set(sweep_cli_cases
  duffing_gamma system_file_text no_attractors n_one n_too_many n_not_integer lo_not_below_hi lo_equals_hi
  not_finite malformed unknown_param unknown_param_system_file value_refused match_tol_zero
  figure_without_sweep figure_unwritable)
foreach(case IN LISTS sweep_cli_cases)
  add_test(NAME evaluator.sweep_cli.${case}
           COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/sweep_cli_test.sh
                   $<TARGET_FILE:attractor-evaluator> ${PROJECT_SOURCE_DIR} ${case})
  set_tests_properties(evaluator.sweep_cli.${case} PROPERTIES TIMEOUT 60)
endforeach()

# `attractor-evaluator export` (policy_export_test.py): policies written by the
# helper (and one trained by the learner) exported to ONNX (onnx.checker, OpenCV
# DNN) and C (cc -std=c99), compared with the project's forward pass; bad input.
# Debian's python3 (python3-onnx, python3-opencv, python3-numpy), not the first
# python3 on PATH.
add_executable(policy_export_helper policy_export_helper.cc)
target_link_libraries(policy_export_helper PRIVATE attractor_run attractor_cli attractor_warnings)
set(export_cases ddpg ddpg_400_300 cem toggle trained bad_format other_system config_mismatch
                 exists missing unparsable bad_bound)
foreach(case IN LISTS export_cases)
  add_test(NAME evaluator.export.${case}
           COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/policy_export_test.py
                   $<TARGET_FILE:attractor-evaluator> $<TARGET_FILE:policy_export_helper>
                   $<TARGET_FILE:attractor-learner> ${CMAKE_BINARY_DIR}/tests/learner/basins.pb
                   ${PROJECT_SOURCE_DIR} ${case})
  set_tests_properties(evaluator.export.${case} PROPERTIES TIMEOUT 60 LABELS export)
endforeach()
set_tests_properties(evaluator.export.trained PROPERTIES FIXTURES_REQUIRED basin_model)

# `run --resume` refuses run directories it cannot continue (no DDS, no model).
add_test(NAME evaluator.run_resume_cli
         COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/run_resume_cli_test.sh
                 $<TARGET_FILE:attractor-evaluator>)
set_tests_properties(evaluator.run_resume_cli PROPERTIES TIMEOUT 60)
