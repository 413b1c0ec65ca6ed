# In-process DDS tests: every participant is loopback only (the default) or
# uses a loopback-only profile the test writes; a domain id from the process
# id and a run id (partition) from the test name keep parallel tests apart.
add_executable(dds_test dds_test.cc)
target_link_libraries(dds_test PRIVATE attractor_dds GTest::gtest_main attractor_warnings)
gtest_discover_tests(dds_test TEST_PREFIX "dds." PROPERTIES TIMEOUT 30)
