# The actor process body on the fakes of tests/fakes (no DDS).
add_executable(actor_process_test actor_process_test.cc)
target_include_directories(actor_process_test PRIVATE ${PROJECT_SOURCE_DIR}/tests)
target_link_libraries(actor_process_test PRIVATE attractor_actor_process GTest::gtest_main
                                                 attractor_warnings)
gtest_discover_tests(actor_process_test TEST_PREFIX "actor." PROPERTIES TIMEOUT 120)

# An actor only loads the basin model: without a cached one it exits 2 with
# one line naming the fix, before any DDS entity, and builds nothing.
add_test(NAME actor.cli.no_cached_model
         COMMAND bash -c [=[cache=$(mktemp -d); trap 'rm -rf "$cache"' EXIT
                           ATTRACTOR_CACHE_DIR=$cache "$1" --run-id x 2>"$cache.err"; rc=$?
                           cat "$cache.err"; err=$(<"$cache.err"); rm -f "$cache.err"
                           ((rc == 2)) && (($(wc -l <<<"$err") == 1)) &&
                           grep -q -- '--prepare-basins' <<<"$err" && [[ -z $(ls -A "$cache") ]]]=]
                 no_cached_model $<TARGET_FILE:attractor-actor>)
set_tests_properties(actor.cli.no_cached_model PROPERTIES TIMEOUT 60)
