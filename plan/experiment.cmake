# The On-RAL loop and its experiments (issue 4). Included from plan/CMakeLists.txt when the
# learn stage (onral_learn) is built.
if(NOT TARGET onral_learn)
  return()
endif()
add_library(onral_experiment STATIC
  ${CMAKE_CURRENT_LIST_DIR}/experiment_simulator.cc ${CMAKE_CURRENT_LIST_DIR}/onral_loop.cc
  ${CMAKE_CURRENT_LIST_DIR}/experiment_config.cc ${CMAKE_CURRENT_LIST_DIR}/experiment_output.cc)
target_include_directories(onral_experiment PUBLIC ${CMAKE_SOURCE_DIR})
target_link_libraries(onral_experiment PUBLIC onral_plan onral_learn onral_common nlohmann_json::nlohmann_json
                      Threads::Threads)
onral_tool(onral-experiment ${CMAKE_CURRENT_LIST_DIR}/tools/onral_experiment.cc LIBS onral_experiment CLI11::CLI11)
if(ONRAL_BUILD_BENCH AND EXISTS ${CMAKE_SOURCE_DIR}/bench/experiment_bench.cc)
  onral_bench(experiment_bench SOURCES ${CMAKE_SOURCE_DIR}/bench/experiment_bench.cc LIBS onral_experiment)
endif()
# The saturating fit of the mean learning curves (Ceres stays inside experiment_curve_fit.cc).
find_package(Ceres QUIET)
if(Ceres_FOUND)
  add_library(onral_experiment_fit STATIC ${CMAKE_CURRENT_LIST_DIR}/experiment_curve_fit.cc)
  target_include_directories(onral_experiment_fit PUBLIC ${CMAKE_SOURCE_DIR})
  target_link_libraries(onral_experiment_fit PRIVATE Ceres::ceres)
  onral_tool(onral-curve-fit ${CMAKE_CURRENT_LIST_DIR}/tools/onral_curve_fit.cc
             LIBS onral_experiment_fit onral_common CLI11::CLI11)
else()
  message(STATUS "Ceres not found: onral-curve-fit is not built")
endif()
