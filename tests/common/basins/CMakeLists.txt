attractor_unit_tests(attractor_basin_build basins adaptive basin_grid basin_model boundary_truth fast_classifier grid_refinement knn_classifier svm_classifier)
# The SVM test compares SvmClassifier with libsvm's own svm_predict.
target_include_directories(basins_svm_classifier_test PRIVATE ${LIBSVM_INCLUDE_DIR})
target_link_libraries(basins_svm_classifier_test PRIVATE ${LIBSVM_LIBRARY})
