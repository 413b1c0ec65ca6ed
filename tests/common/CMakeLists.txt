# Unit tests of the simulation core, a file per source file.
foreach(name rng duffing integrator attractors labeler episode proto_convert config)
  add_executable(${name}_test ${name}_test.cc)
  target_include_directories(${name}_test PRIVATE ${PROJECT_SOURCE_DIR}/tests)
  target_link_libraries(${name}_test PRIVATE attractor_common GTest::gtest_main attractor_warnings)
  gtest_discover_tests(${name}_test TEST_PREFIX "common." PROPERTIES TIMEOUT 300)
endforeach()
