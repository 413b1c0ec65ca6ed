# Basin models: grids, refinement, the fast, knn, svm and truth classifiers,
# boundary-truth, the model file and the reward basins of a run. Classifying
# needs no libsvm (svm_classifier.h).
add_library(attractor_basins STATIC
  basin_grid.cc
  basin_model.cc
  boundary_truth.cc
  fast_classifier.cc
  grid_refinement.cc
  knn_classifier.cc
  reward_basins.cc
  svm_classifier.cc
)
target_link_libraries(attractor_basins PUBLIC attractor_common PRIVATE attractor_warnings)

# Building basin models: BuildBasinModel (what `basins build`, the learner and
# deploy/train call) and the SVM fit, the one place that links libsvm
# (Debian libsvm-dev), PRIVATE. attractor-actor does not link this.
add_library(attractor_basin_build STATIC adaptive.cc build.cc svm_fit.cc)
target_link_libraries(attractor_basin_build PUBLIC attractor_basins PRIVATE attractor_warnings)
find_path(LIBSVM_INCLUDE_DIR libsvm/svm.h REQUIRED)
find_library(LIBSVM_LIBRARY svm REQUIRED)
target_include_directories(attractor_basin_build PRIVATE ${LIBSVM_INCLUDE_DIR})
target_link_libraries(attractor_basin_build PRIVATE ${LIBSVM_LIBRARY})
