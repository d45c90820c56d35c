# The On-RAL loop's units: the loop, its configs, belief calibration, the curve fit.
if(TARGET onral_experiment)
  onral_test(plan_experiment_loop_test SOURCES loop_test.cc LIBS onral_experiment)
  onral_test(plan_experiment_config_test SOURCES config_test.cc LIBS onral_experiment)
  onral_test(plan_experiment_belief_calibration_test SOURCES belief_calibration_test.cc LIBS onral_experiment)
endif()
if(TARGET onral_experiment_fit)
  onral_test(plan_experiment_curve_fit_test SOURCES curve_fit_test.cc LIBS onral_experiment_fit)
endif()
