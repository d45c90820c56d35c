if(TARGET onral_learn)
  onral_test(learn_test SOURCES confusion_test.cc folds_test.cc svm_classifier_test.cc
             cross_validation_test.cc LIBS onral_learn)
endif()
if(TARGET onral_learn)
  onral_test(learn_cache_test SOURCES learn_cache_test.cc LIBS onral_learn)
endif()
if(TARGET onral_learn)
  onral_test(learn_inputs_test SOURCES learn_inputs_test.cc LIBS onral_learn)
  add_dependencies(learn_inputs_test onral-learn)  # runs the binary
endif()
