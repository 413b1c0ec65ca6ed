# The shipped example systems (deploy/systems/*.toml), trained as the README
# says: each must reach >= 90% verified success at its stated bound. Every case
# builds its own basin model (a fresh machine has no cache).
add_test(NAME examples.double_well_model
         COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/examples_test.sh ${PROJECT_SOURCE_DIR}
                 ${CMAKE_BINARY_DIR} model)
set_tests_properties(examples.double_well_model PROPERTIES FIXTURES_SETUP double_well_model
                     TIMEOUT 600)
foreach(case double_well toggle_switch double_well_end_to_end coupled_duffing bad_input)
  add_test(NAME examples.${case}
           COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/examples_test.sh ${PROJECT_SOURCE_DIR}
                   ${CMAKE_BINARY_DIR} ${case})
  set_tests_properties(examples.${case} PROPERTIES TIMEOUT 900)
endforeach()
set_tests_properties(examples.double_well PROPERTIES FIXTURES_REQUIRED double_well_model)
