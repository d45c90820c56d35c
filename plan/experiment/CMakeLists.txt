# The On-RAL loop and its experiments: the loop (its rules, and the runner's setup, trials,
# training and evaluation), the recorded trials it replays, configs, outputs, calibration; the
# curve fit (Ceres stays inside curve_fit.cc).
add_library(onral_experiment STATIC recorded_trials.cc loop.cc loop_runner.cc loop_trial.cc
                                    loop_training.cc loop_evaluation.cc config.cc output.cc
                                    belief_calibration.cc strategy_rules.cc)
target_include_directories(onral_experiment PUBLIC ${CMAKE_SOURCE_DIR})
target_link_libraries(onral_experiment PUBLIC onral_plan onral_learn onral_common nlohmann_json::nlohmann_json
                      Threads::Threads)
onral_tool(onral-experiment tools/onral_experiment.cc LIBS onral_experiment CLI11::CLI11)
# The saturating fit of the mean learning curves.
find_package(Ceres QUIET)
if(Ceres_FOUND)
  add_library(onral_experiment_fit STATIC curve_fit.cc)
  target_include_directories(onral_experiment_fit PUBLIC ${CMAKE_SOURCE_DIR})
  target_link_libraries(onral_experiment_fit PRIVATE Ceres::ceres)
  onral_tool(onral-curve-fit tools/onral_curve_fit.cc LIBS onral_experiment_fit onral_common CLI11::CLI11)
else()
  message(STATUS "Ceres not found: onral-curve-fit is not built")
endif()
