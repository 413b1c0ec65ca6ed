# In-process DDS tests: every participant is loopback only (the default) or
# uses a loopback-only profile the test writes; a domain id from the process
# id and a run id (partition) from the test name keep parallel tests apart.
add_executable(dds_test dds_test.cc)
target_link_libraries(dds_test PRIVATE attractor_dds GTest::gtest_main attractor_warnings)

# attractor-rogue (test tool): a hostile peer publishing malformed Trajectory
# envelopes and hostile Policy snapshots (hijack, final, incarnation, another
# system); dds_test, distributed.rogue and security.attacks run it.
add_executable(attractor-rogue rogue_publisher.cc)
target_link_libraries(attractor-rogue PRIVATE attractor_dds attractor_proto attractor_common
                      CLI11::CLI11 attractor_warnings)
add_dependencies(dds_test attractor-rogue)
target_compile_definitions(dds_test PRIVATE ATTRACTOR_ROGUE="$<TARGET_FILE:attractor-rogue>")
# One test per process (as gtest_discover_tests runs them): Fast DDS 2.9 numbers
# a process's participants without reusing ids, and a participant past id 31
# is outside the loopback initial-peer range (ParticipantOptions::
# max_local_participants, 32), so it discovers no one. Run as one process,
# dds_test's later Topics tests fail for that alone (checked: with the range at
# 120 they pass); the project's processes create one or two participants each.
# Under AddressSanitizer, libfastrtps 2.9 itself deletes a StatisticsReaderImpl
# through its base (new-delete-type-mismatch inside the library); that check
# is off for these tests, every other ASan check stays on.
gtest_discover_tests(dds_test TEST_PREFIX "dds." PROPERTIES TIMEOUT 30
                     ENVIRONMENT "ASAN_OPTIONS=new_delete_type_mismatch=0")

# Defence in depth: default participants in a namespace whose only exit leads
# to a sink namespace send it zero packets (needs root and iproute2; skipped
# otherwise).
add_test(NAME dds.zero_packets_off_loopback
         COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/zero_packets_test.sh $<TARGET_FILE:dds_test>)
set_tests_properties(dds.zero_packets_off_loopback PROPERTIES TIMEOUT 180 SKIP_RETURN_CODE 77
                     LABELS netns RUN_SERIAL TRUE)

# DDS Security with real learner, actor and evaluator processes and
# deploy/security's credentials (README "DDS Security"). Secured participants
# started in the same instant sometimes never authenticate each other (Fast
# DDS 2.9: security.secured_run failed 3 of 12 times so; 0 of 12 with the
# learner started a second before the others, as the tests and deploy/train
# --secure now do). One at a time, so that load does not stretch that second.
# attacks and attacks_control: issue #15's attacks by attractor-rogue under
# security.
foreach(case secured_run no_credentials access_control bad_files foreign_policy deploy_train tool
             attacks attacks_control)
  add_test(NAME security.${case}
           COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/security_test.sh
                   ${PROJECT_SOURCE_DIR}/deploy/security $<TARGET_FILE:attractor-learner>
                   $<TARGET_FILE:attractor-actor> $<TARGET_FILE:attractor-evaluator>
                   ${CMAKE_BINARY_DIR}/tests/learner/basins.pb ${case} $<TARGET_FILE:attractor-rogue>)
  set_tests_properties(security.${case} PROPERTIES FIXTURES_REQUIRED basin_model TIMEOUT 150
                       LABELS security RUN_SERIAL TRUE)
endforeach()
set_tests_properties(security.attacks PROPERTIES TIMEOUT 240)
