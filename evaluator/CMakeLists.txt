# Evaluation and basin tools (library) and the attractor-evaluator executable.
add_library(attractor_evaluator STATIC
  basin_grid.cc
  basin_model.cc
  commands.cc
  evaluation.cc
  fast_classifier.cc
)
target_link_libraries(attractor_evaluator PUBLIC attractor_common attractor_actor
                      PRIVATE attractor_warnings)

add_executable(attractor-evaluator main.cc)
target_link_libraries(attractor-evaluator PRIVATE attractor_evaluator CLI11::CLI11 attractor_warnings)
