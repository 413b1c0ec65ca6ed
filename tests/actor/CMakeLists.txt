# Unit tests of the rollout worker and exploration noise, a file per source file.
foreach(name rollout noise)
  add_executable(actor_${name}_test ${name}_test.cc)
  target_include_directories(actor_${name}_test PRIVATE ${PROJECT_SOURCE_DIR}/tests)
  target_link_libraries(actor_${name}_test PRIVATE attractor_actor GTest::gtest_main
                                                   attractor_warnings)
  gtest_discover_tests(actor_${name}_test TEST_PREFIX "actor." PROPERTIES TIMEOUT 120)
endforeach()
