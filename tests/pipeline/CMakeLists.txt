# Tests of the On-RAL loop and its experiment pipeline (issue 4).
if(TARGET onral_experiment)
  onral_test(onral_loop_test SOURCES onral_loop_test.cc LIBS onral_experiment)
  onral_test(experiment_config_test SOURCES experiment_config_test.cc LIBS onral_experiment)
endif()
