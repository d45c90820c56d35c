# The plan stage: POMDP models, Cassandra files, the point-based solver, policies, beliefs.
# Needs only the common units and learn's observation-model contract.
add_library(onral_plan STATIC
  pomdp.cc cassandra_format.cc itrs_reward.cc onral_model.cc belief.cc belief_calibration.cc alpha_vectors.cc
  solver.cc solver_kernels.cc solver_relaxations.cc solver_policy_graph.cc solver_controller.cc
  simulator.cc)
target_include_directories(onral_plan PUBLIC ${CMAKE_SOURCE_DIR})
target_link_libraries(onral_plan PUBLIC onral_common onral_learn_core)

if(ONRAL_BUILD_PLAN)
  onral_tool(onral-plan tools/onral_plan.cc LIBS onral_plan)
  if(ONRAL_BUILD_BENCH)
    onral_bench(plan_solver_bench SOURCES ${CMAKE_SOURCE_DIR}/bench/plan_solver_bench.cc LIBS onral_plan)
  endif()
endif()
include(${CMAKE_CURRENT_SOURCE_DIR}/experiment.cmake OPTIONAL)  # issue 4: the On-RAL loop, guarded inside on TARGET onral_learn
