# Unit tests of the learner library, a file per source file.
foreach(name critic critic_proto adam ddpg_update cem_fit replay_buffer cem ddpg trainer checkpoint)
  add_executable(learner_${name}_test ${name}_test.cc)
  target_include_directories(learner_${name}_test PRIVATE ${PROJECT_SOURCE_DIR}/tests)
  target_link_libraries(learner_${name}_test PRIVATE attractor_learner GTest::gtest_main
                                                     attractor_warnings)
  gtest_discover_tests(learner_${name}_test TEST_PREFIX "learner." PROPERTIES TIMEOUT 120)
endforeach()

# End-to-end in-process training at F = 4, both algorithms and directions,
# against one basin model built once for these tests (a CTest fixture).
add_test(NAME learner.basin_model_fixture
         COMMAND attractor-evaluator basins build --no-progress --check-samples 500
                 --out ${CMAKE_CURRENT_BINARY_DIR}/basins.pb)
set_tests_properties(learner.basin_model_fixture PROPERTIES FIXTURES_SETUP basin_model TIMEOUT 180)
foreach(run "cem;SA;LA" "cem;LA;SA" "ddpg;SA;LA" "ddpg;LA;SA")
  list(GET run 0 algo)
  list(GET run 1 from)
  list(GET run 2 to)
  add_test(NAME learner.training.${algo}_${from}_${to}
           COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/training_test.sh
                   $<TARGET_FILE:attractor-learner> ${CMAKE_CURRENT_BINARY_DIR}/basins.pb
                   ${algo} ${from} ${to})
  set_tests_properties(learner.training.${algo}_${from}_${to}
                       PROPERTIES FIXTURES_REQUIRED basin_model TIMEOUT 300)
endforeach()

# attractor-learner's command line: bad input exits 2 with one line.
set(learner_cli_cases
  not_in_process bound_zero bound_negative bound_not_number empty_curriculum bound_trailing_comma
  bound_hex bound_tiny bound_huge seed_too_large seed_negative unknown_algo
  unknown_attractor episodes_zero size_limits unknown_noise unknown_cem_target cem_ablation_flags model_other_parameters
  model_corrupted run_dir_taken check_run_dir unwritable_outputs preact_negative preact_config episode_length json_summary report resume_in_process
  dds_run_dir min_actors success_reward evaluator_bad_input constraint_flags randomize_flags record_trajectories init_policy help)
foreach(case IN LISTS learner_cli_cases)
  add_test(NAME learner.cli.${case}
           COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/learner_cli_test.sh
                   $<TARGET_FILE:attractor-learner> ${CMAKE_CURRENT_BINARY_DIR}/basins.pb ${case}
                   $<TARGET_FILE:attractor-evaluator>)
  set_tests_properties(learner.cli.${case} PROPERTIES FIXTURES_REQUIRED basin_model TIMEOUT 60
                                                      SKIP_RETURN_CODE 77)
endforeach()

# The distributed learner's loop on the fakes of tests/fakes (no DDS).
add_executable(learner_dds_trainer_test dds_trainer_test.cc)
target_include_directories(learner_dds_trainer_test PRIVATE ${PROJECT_SOURCE_DIR}/tests)
target_link_libraries(learner_dds_trainer_test PRIVATE attractor_learner_dds GTest::gtest_main
                                                       attractor_warnings)
gtest_discover_tests(learner_dds_trainer_test TEST_PREFIX "learner." PROPERTIES TIMEOUT 120)

# Constraints (issue #13): a trained policy never exceeds them in any recorded
# trajectory. constraint_check reads a run's trajectories.pb and checks every
# step; constraints_test.sh trains with them (in-process) and runs it.
add_executable(constraint_check constraint_check.cc)
target_link_libraries(constraint_check PRIVATE attractor_run attractor_warnings)
foreach(algo cem ddpg)
  add_test(NAME learner.constraints.${algo}
           COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/constraints_test.sh
                   $<TARGET_FILE:attractor-learner> ${CMAKE_CURRENT_BINARY_DIR}/basins.pb
                   $<TARGET_FILE:constraint_check> ${algo})
  set_tests_properties(learner.constraints.${algo}
                       PROPERTIES FIXTURES_REQUIRED basin_model TIMEOUT 300)
endforeach()

# Domain randomization (issue #17 item 3): a short in-process run with
# --randomize; randomize_check reads its trajectories.pb.
add_executable(randomize_check randomize_check.cc)
target_link_libraries(randomize_check PRIVATE attractor_run attractor_warnings)
foreach(algo cem ddpg)
  add_test(NAME learner.randomize.${algo}
           COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/randomize_test.sh
                   $<TARGET_FILE:attractor-learner> ${CMAKE_CURRENT_BINARY_DIR}/basins.pb
                   $<TARGET_FILE:randomize_check> ${algo})
  set_tests_properties(learner.randomize.${algo}
                       PROPERTIES FIXTURES_REQUIRED basin_model TIMEOUT 600)
endforeach()
