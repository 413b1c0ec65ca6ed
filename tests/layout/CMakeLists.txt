# The layering rule (README "Layout") and what it buys: the actor binary
# carries no learner algorithm and no libsvm.
add_test(NAME layout.include_rule
         COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/include_rule_test.sh ${PROJECT_SOURCE_DIR})
add_test(NAME layout.include_rule_self_test
         COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/include_rule_test.sh --self-test)
add_test(NAME layout.actor_symbols
         COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/actor_symbols_test.sh
                 $<TARGET_FILE:attractor-actor> $<TARGET_FILE:attractor-learner>)
set_tests_properties(layout.include_rule layout.include_rule_self_test layout.actor_symbols
                     PROPERTIES TIMEOUT 60)
