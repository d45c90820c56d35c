# The learn stage proper (libsvm). Included by learn/CMakeLists.txt when ONRAL_BUILD_LEARN.
add_library(onral_learn STATIC
  confusion.cc folds.cc svm_classifier.cc dataset.cc cross_validation.cc models.cc
  attribute_selection.cc artefacts.cc learn_cache.cc)
target_include_directories(onral_learn PUBLIC ${CMAKE_SOURCE_DIR})
target_link_libraries(onral_learn PUBLIC onral_learn_core onral_extract_core PRIVATE svm Eigen3::Eigen)
onral_tool(onral-learn tools/onral_learn.cc LIBS onral_learn)
onral_bench(learn_bench SOURCES ${CMAKE_SOURCE_DIR}/bench/learn_bench.cc LIBS onral_learn)
