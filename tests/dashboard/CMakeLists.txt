# The web dashboard (`attractor-evaluator serve`, evaluator/dashboard*.h).

# Pure parts: --listen, SSE framing, JSON shaping, status, peers.
add_executable(dashboard_test dashboard_test.cc)
target_include_directories(dashboard_test PRIVATE ${PROJECT_SOURCE_DIR}/tests)
target_link_libraries(dashboard_test PRIVATE attractor_dashboard GTest::gtest_main
                                             attractor_warnings)
gtest_discover_tests(dashboard_test TEST_PREFIX "dashboard." PROPERTIES TIMEOUT 60)

# Bad input and the JSON endpoints, without a browser (curl, jq).
set(serve_cli_cases no_source missing_dir not_a_dir bad_listen domain_alone port_in_use
                    off_loopback api interrupted secured)
foreach(case IN LISTS serve_cli_cases)
  add_test(NAME dashboard.serve_cli.${case}
           COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/serve_cli_test.sh
                   $<TARGET_FILE:attractor-evaluator> $<TARGET_FILE:attractor-learner>
                   ${CMAKE_BINARY_DIR}/tests/learner/basins.pb ${case}
                   $<TARGET_FILE:attractor-actor>)
  set_tests_properties(dashboard.serve_cli.${case} PROPERTIES TIMEOUT 60)
endforeach()
set_tests_properties(dashboard.serve_cli.api dashboard.serve_cli.interrupted
                     dashboard.serve_cli.secured PROPERTIES FIXTURES_REQUIRED basin_model)
set_tests_properties(dashboard.serve_cli.secured PROPERTIES LABELS security RUN_SERIAL TRUE)

# The page in headless chromium during a live distributed run (label browser);
# screenshots into this build directory; SKIP (77) without a browser.
add_test(NAME dashboard.browser
         COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/browser_test.sh
                 $<TARGET_FILE:attractor-learner> $<TARGET_FILE:attractor-actor>
                 $<TARGET_FILE:attractor-evaluator> ${CMAKE_BINARY_DIR}/tests/learner/basins.pb
                 ${CMAKE_CURRENT_BINARY_DIR})
set_tests_properties(dashboard.browser PROPERTIES FIXTURES_REQUIRED basin_model TIMEOUT 150
                     LABELS browser SKIP_RETURN_CODE 77)
