# Unit tests of the rollout worker, a file per source file.
add_executable(actor_rollout_test rollout_test.cc)
target_include_directories(actor_rollout_test PRIVATE ${PROJECT_SOURCE_DIR}/tests)
target_link_libraries(actor_rollout_test PRIVATE attractor_actor GTest::gtest_main attractor_warnings)
gtest_discover_tests(actor_rollout_test TEST_PREFIX "actor." PROPERTIES TIMEOUT 120)
