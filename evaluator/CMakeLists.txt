# Evaluation and basin tools (library) and the attractor-evaluator executable.
add_library(attractor_evaluator STATIC
  basin_grid.cc
  basin_model.cc
  basin_plot.cc
  boundary_truth.cc
  commands.cc
  evaluation.cc
  fast_classifier.cc
  gnuplot.cc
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

# Run reports: figures of a training run, and of a reproduction (many runs),
# which replay their saved policies (so this part links the learner, which
# itself links attractor_evaluator).
add_library(attractor_report STATIC run_report.cc reproduction_report.cc)
target_link_libraries(attractor_report PUBLIC attractor_evaluator attractor_learner
                      PRIVATE tomlplusplus::tomlplusplus attractor_warnings)

# The evaluator process of the distributed runtime (DDS).
add_library(attractor_evaluator_dds STATIC eval_process.cc)
target_link_libraries(attractor_evaluator_dds PUBLIC attractor_report attractor_dds
                      PRIVATE attractor_warnings)

add_executable(attractor-evaluator main.cc)
target_link_libraries(attractor-evaluator PRIVATE attractor_evaluator_dds CLI11::CLI11
                      attractor_warnings)
