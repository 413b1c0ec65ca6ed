# Unit tests of the simulation core, a file per source file.
foreach(name rng duffing integrator per_state_rk attractors labeler episode proto_convert config expression
             system_file constraints randomization)
  add_executable(${name}_test ${name}_test.cc)
  target_include_directories(${name}_test PRIVATE ${PROJECT_SOURCE_DIR}/tests)
  target_link_libraries(${name}_test PRIVATE attractor_common GTest::gtest_main attractor_warnings)
  gtest_discover_tests(${name}_test TEST_PREFIX "common." PROPERTIES TIMEOUT 300)
endforeach()
# system_file_test loads the shipped examples in deploy/systems/.
target_compile_definitions(system_file_test PRIVATE ATTRACTOR_SOURCE_DIR="${PROJECT_SOURCE_DIR}")

# One folder per common/ library: its unit tests, a file per source file.
# attractor_unit_tests(LIBRARY PREFIX NAMES...)
function(attractor_unit_tests library prefix)
  foreach(name IN LISTS ARGN)
    add_executable(${prefix}_${name}_test ${name}_test.cc)
    target_include_directories(${prefix}_${name}_test PRIVATE ${PROJECT_SOURCE_DIR}/tests)
    target_link_libraries(${prefix}_${name}_test PRIVATE ${library} GTest::gtest_main
                                                        attractor_warnings)
    gtest_discover_tests(${prefix}_${name}_test TEST_PREFIX "${prefix}." PROPERTIES TIMEOUT 120)
  endforeach()
endfunction()

add_subdirectory(policy)
add_subdirectory(rollout)
add_subdirectory(basins)
add_subdirectory(run)
add_subdirectory(cli)
