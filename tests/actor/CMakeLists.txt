# The actor process body on the fakes of tests/fakes (no DDS).
add_executable(actor_process_test actor_process_test.cc)
target_include_directories(actor_process_test PRIVATE ${PROJECT_SOURCE_DIR}/tests)
target_link_libraries(actor_process_test PRIVATE attractor_actor_process GTest::gtest_main
                                                 attractor_warnings)
gtest_discover_tests(actor_process_test TEST_PREFIX "actor." PROPERTIES TIMEOUT 120)
