# Unit tests of the learner library, a file per source file.
foreach(name mlp critic adam ddpg_update cem_fit network_proto)
  add_executable(learner_${name}_test ${name}_test.cc)
  target_include_directories(learner_${name}_test PRIVATE ${PROJECT_SOURCE_DIR}/tests)
  target_link_libraries(learner_${name}_test PRIVATE attractor_learner GTest::gtest_main
                                                     attractor_warnings)
  gtest_discover_tests(learner_${name}_test TEST_PREFIX "learner." PROPERTIES TIMEOUT 120)
endforeach()
