add_executable(idl_test idl_test.cc)
target_link_libraries(idl_test PRIVATE attractor_proto attractor_dds_types GTest::gtest_main
                      attractor_warnings)
gtest_discover_tests(idl_test)
