# The Python module (deploy/python) under pytest, with Debian's Python; the
# rollout worker's side of the bit-for-bit rollout test.
add_executable(attractor-rollout-reference rollout_reference.cc)
target_link_libraries(attractor-rollout-reference PRIVATE attractor_rollout attractor_basins
                      attractor_run attractor_warnings)

foreach(name vector_env train exported_policy)
  add_test(NAME python.${name}
           COMMAND ${Python3_EXECUTABLE} -m pytest -q -p no:cacheprovider
                   ${CMAKE_CURRENT_SOURCE_DIR}/test_${name}.py
           WORKING_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR})
  set_tests_properties(python.${name} PROPERTIES
    FIXTURES_REQUIRED basin_model TIMEOUT 300
    ENVIRONMENT "PYTHONPATH=${CMAKE_BINARY_DIR}/python;ATTRACTOR_TEST_SOURCE=${PROJECT_SOURCE_DIR};ATTRACTOR_TEST_BIN=${CMAKE_BINARY_DIR}/bin;ATTRACTOR_TEST_BASINS=${CMAKE_BINARY_DIR}/tests/learner/basins.pb;ATTRACTOR_TEST_DOUBLE_WELL=${CMAKE_BINARY_DIR}/tests/examples/double-well.pb")
endforeach()
# The system-file case uses the double-well example's model.
set_tests_properties(python.vector_env PROPERTIES FIXTURES_REQUIRED "basin_model;double_well_model")

# The shipped example (deploy/python/examples/switch.py) trains, replays a
# switch and writes its figure.
add_test(NAME python.example
         COMMAND bash -c [[rm -rf example && "$1" "$2" --out example --episodes 3 --basin-model "$3" >out.txt &&
                           cat out.txt && grep -q '^trained: verified success' out.txt &&
                           grep -q '^switch: ' out.txt && test -s example/switch.png &&
                           test -s example/run/policy-F4.pb]]
                 example ${Python3_EXECUTABLE} ${PROJECT_SOURCE_DIR}/deploy/python/examples/switch.py
                 ${CMAKE_BINARY_DIR}/tests/learner/basins.pb
         WORKING_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR})
set_tests_properties(python.example PROPERTIES FIXTURES_REQUIRED basin_model TIMEOUT 300
                     ENVIRONMENT "PYTHONPATH=${CMAKE_BINARY_DIR}/python")
