# A third-party DDS client (issue #21): its own `fastddsgen -cs` generation of
# idl/attractor.idl in this build directory and a small program on those types
# (plus libprotobuf and the generated attractor.pb.* to decode bodies), not
# the project's DDS library. Generated code does not get the project's warnings.
find_program(FASTDDSGEN_EXECUTABLE fastddsgen REQUIRED)
set(_client_gen_dir ${CMAKE_CURRENT_BINARY_DIR}/client_gen)
set(_client_gen_files
    ${_client_gen_dir}/attractor.h
    ${_client_gen_dir}/attractor.cxx
    ${_client_gen_dir}/attractorPubSubTypes.h
    ${_client_gen_dir}/attractorPubSubTypes.cxx)
add_custom_command(
  OUTPUT ${_client_gen_files}
  COMMAND ${CMAKE_COMMAND} -E make_directory ${_client_gen_dir}
  COMMAND ${FASTDDSGEN_EXECUTABLE} -cs -replace -d ${_client_gen_dir}
          ${PROJECT_SOURCE_DIR}/idl/attractor.idl
  DEPENDS ${PROJECT_SOURCE_DIR}/idl/attractor.idl
  COMMENT "fastddsgen -cs attractor.idl (third-party client)"
  VERBATIM)
add_library(third_party_client_types STATIC ${_client_gen_files})
target_include_directories(third_party_client_types PUBLIC ${_client_gen_dir})
target_link_libraries(third_party_client_types PUBLIC fastrtps fastcdr)

add_executable(third-party-client third_party_client.cc)
target_link_libraries(third-party-client PRIVATE third_party_client_types attractor_proto
                      attractor_warnings)
add_executable(stuck-trajectory-reader stuck_reader.cc)
target_link_libraries(stuck-trajectory-reader PRIVATE third_party_client_types attractor_warnings)

# The client against a short real local run (learner, actor, evaluator) through
# the shipped profile deploy/dds/client-profile.xml.
add_test(NAME clients.third_party_client
         COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/third_party_client_test.sh
                 $<TARGET_FILE:attractor-learner> $<TARGET_FILE:attractor-actor>
                 $<TARGET_FILE:attractor-evaluator> ${CMAKE_BINARY_DIR}/tests/learner/basins.pb
                 $<TARGET_FILE:third-party-client> ${PROJECT_SOURCE_DIR}/deploy/dds/client-profile.xml)
set_tests_properties(clients.third_party_client PROPERTIES FIXTURES_REQUIRED basin_model
                     TIMEOUT 150 LABELS clients)

# The same run inside a network namespace whose only exit leads to a sink
# namespace (tests/dds/zero_packets_test.sh): the client, learner, actor and
# evaluator send it zero packets (needs root and iproute2; skipped otherwise).
# Here the client gets the profile through FASTRTPS_DEFAULT_PROFILES_FILE.
add_test(NAME clients.zero_packets_off_loopback
         COMMAND bash ${PROJECT_SOURCE_DIR}/tests/dds/zero_packets_test.sh --
                 env CLIENT_PROFILE_VIA_ENV=1 bash ${CMAKE_CURRENT_SOURCE_DIR}/third_party_client_test.sh
                 $<TARGET_FILE:attractor-learner> $<TARGET_FILE:attractor-actor>
                 $<TARGET_FILE:attractor-evaluator> ${CMAKE_BINARY_DIR}/tests/learner/basins.pb
                 $<TARGET_FILE:third-party-client> ${PROJECT_SOURCE_DIR}/deploy/dds/client-profile.xml)
set_tests_properties(clients.zero_packets_off_loopback PROPERTIES FIXTURES_REQUIRED basin_model
                     TIMEOUT 180 SKIP_RETURN_CODE 77 LABELS "clients;netns" RUN_SERIAL TRUE)

# The same client against a secured run (deploy/security credentials for the
# run's processes, none for the client): it receives nothing and reaches no
# reader, while the run completes.
add_test(NAME clients.secured_run_without_credentials
         COMMAND env CLIENT_SECURED_RUN=${PROJECT_SOURCE_DIR}/deploy/security
                 bash ${CMAKE_CURRENT_SOURCE_DIR}/third_party_client_test.sh
                 $<TARGET_FILE:attractor-learner> $<TARGET_FILE:attractor-actor>
                 $<TARGET_FILE:attractor-evaluator> ${CMAKE_BINARY_DIR}/tests/learner/basins.pb
                 $<TARGET_FILE:third-party-client> ${PROJECT_SOURCE_DIR}/deploy/dds/client-profile.xml)
set_tests_properties(clients.secured_run_without_credentials PROPERTIES FIXTURES_REQUIRED basin_model
                     TIMEOUT 150 LABELS "clients;security" RUN_SERIAL TRUE)

# The same client with the run's "client" identity (deploy/security
# client-profile: the shipped profile, secured): everything of the open run
# holds in the secured one.
add_test(NAME clients.secured_run_with_credentials
         COMMAND env CLIENT_SECURED_RUN=${PROJECT_SOURCE_DIR}/deploy/security CLIENT_CREDENTIALS=1
                 bash ${CMAKE_CURRENT_SOURCE_DIR}/third_party_client_test.sh
                 $<TARGET_FILE:attractor-learner> $<TARGET_FILE:attractor-actor>
                 $<TARGET_FILE:attractor-evaluator> ${CMAKE_BINARY_DIR}/tests/learner/basins.pb
                 $<TARGET_FILE:third-party-client> ${PROJECT_SOURCE_DIR}/deploy/dds/client-profile.xml)
set_tests_properties(clients.secured_run_with_credentials PROPERTIES FIXTURES_REQUIRED basin_model
                     TIMEOUT 150 LABELS "clients;security" RUN_SERIAL TRUE)

# A stuck, then frozen, third-party Trajectory reader (never takes, holds one
# sample) in a CEM run: the actor's writes never block or fail, the learner
# uses every trajectory and counts no foreign writer.
add_test(NAME clients.stuck_reader_cannot_stall_actors
         COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/stuck_reader_test.sh
                 $<TARGET_FILE:attractor-learner> $<TARGET_FILE:attractor-actor>
                 $<TARGET_FILE:attractor-evaluator> ${CMAKE_BINARY_DIR}/tests/learner/basins.pb
                 $<TARGET_FILE:stuck-trajectory-reader> ${PROJECT_SOURCE_DIR}/deploy/dds/client-profile.xml)
set_tests_properties(clients.stuck_reader_cannot_stall_actors PROPERTIES FIXTURES_REQUIRED basin_model
                     TIMEOUT 150 LABELS clients)
