# Evaluation and basin tools (library) and the attractor-evaluator executable.
add_library(attractor_evaluator STATIC
  basin_grid.cc
  basin_model.cc
  basin_plot.cc
  commands.cc
  evaluation.cc
  fast_classifier.cc
  grid_refinement.cc
  svm_classifier.cc
)
target_link_libraries(attractor_evaluator PUBLIC attractor_common attractor_actor
                      PRIVATE attractor_warnings)

# libsvm (Debian libsvm-dev) for the svm basin classifier.
find_path(LIBSVM_INCLUDE_DIR libsvm/svm.h REQUIRED)
find_library(LIBSVM_LIBRARY svm REQUIRED)
target_include_directories(attractor_evaluator PRIVATE ${LIBSVM_INCLUDE_DIR})
target_link_libraries(attractor_evaluator PRIVATE ${LIBSVM_LIBRARY})

add_executable(attractor-evaluator main.cc)
target_link_libraries(attractor-evaluator PRIVATE attractor_evaluator CLI11::CLI11 attractor_warnings)
