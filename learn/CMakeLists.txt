# Light core: the observation-model file (Theta), which plan reads.
add_library(onral_learn_core STATIC observation_model.cc)
target_include_directories(onral_learn_core PUBLIC ${CMAKE_SOURCE_DIR})
target_link_libraries(onral_learn_core PUBLIC onral_common)

# The learn stage proper (libsvm).
if(ONRAL_BUILD_LEARN)
  add_library(onral_learn STATIC
    confusion.cc folds.cc svm_classifier.cc dataset.cc cross_validation.cc models.cc
    attribute_selection.cc artefacts.cc learn_cache.cc)
  target_include_directories(onral_learn PUBLIC ${CMAKE_SOURCE_DIR})
  target_link_libraries(onral_learn PUBLIC onral_learn_core onral_extract_core PRIVATE svm Eigen3::Eigen)
  onral_tool(onral-learn tools/onral_learn.cc LIBS onral_learn)
endif()
