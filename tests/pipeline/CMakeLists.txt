# Tests of the On-RAL loop and its experiment pipeline (issue 4).
if(TARGET onral_experiment)
  onral_test(onral_loop_test SOURCES onral_loop_test.cc LIBS onral_experiment)
  onral_test(experiment_config_test SOURCES experiment_config_test.cc LIBS onral_experiment)
endif()
if(TARGET onral_experiment_fit)
  onral_test(experiment_curve_fit_test SOURCES experiment_curve_fit_test.cc LIBS onral_experiment_fit)
endif()
# End to end on generated recordings with the real binaries (issue 5, tests/pipeline/synth_e2e_test.cc).
if(TARGET onral-synth AND TARGET onral-extract AND TARGET onral-learn AND TARGET onral-experiment)
  onral_test(synth_e2e_test SOURCES synth_e2e_test.cc LIBS onral_common)
  add_dependencies(synth_e2e_test onral-synth onral-extract onral-learn onral-experiment)
endif()
