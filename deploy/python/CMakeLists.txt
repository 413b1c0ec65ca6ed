# The Python module attractor_selection: build/python/attractor_selection/
# (__init__.py and the pybind11 extension _core), importable with
# PYTHONPATH=build/python (Python and pybind11: the top-level CMakeLists.txt).

set(ATTRACTOR_PYTHON_DIR ${CMAKE_BINARY_DIR}/python/attractor_selection)
pybind11_add_module(attractor_python_core bindings.cc)
set_target_properties(attractor_python_core PROPERTIES OUTPUT_NAME _core
                      LIBRARY_OUTPUT_DIRECTORY ${ATTRACTOR_PYTHON_DIR})
target_include_directories(attractor_python_core PRIVATE ${PROJECT_SOURCE_DIR})
target_link_libraries(attractor_python_core PRIVATE attractor_learner_cli attractor_evaluator
                      attractor_rollout attractor_warnings)

# The pure-Python part, copied next to the extension at build time.
add_custom_command(
  OUTPUT ${ATTRACTOR_PYTHON_DIR}/__init__.py
  COMMAND ${CMAKE_COMMAND} -E copy ${CMAKE_CURRENT_SOURCE_DIR}/attractor_selection/__init__.py
          ${ATTRACTOR_PYTHON_DIR}/__init__.py
  DEPENDS attractor_selection/__init__.py)
add_custom_target(attractor_python ALL DEPENDS ${ATTRACTOR_PYTHON_DIR}/__init__.py attractor_python_core)
