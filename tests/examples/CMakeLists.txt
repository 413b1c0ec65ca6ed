# The shipped examples (README), end to end: each test builds its system's
# basin model itself (no cached model on a fresh machine) and trains in-process.
add_test(NAME examples.coupled_duffing
         COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/coupled_duffing_test.sh
                 $<TARGET_FILE:attractor-learner> $<TARGET_FILE:attractor-evaluator>
                 ${PROJECT_SOURCE_DIR}/deploy/systems/coupled-duffing.toml)
set_tests_properties(examples.coupled_duffing PROPERTIES TIMEOUT 900)
