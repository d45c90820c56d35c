# The plan stage's core: POMDP models, Cassandra files, beliefs, simulation, alpha vectors, the
# ITRS reward, the On-RAL model and its relaxations, and the solver (plan/solver/, behind
# plan/solver.h). Needs only the common units and learn's observation-model contract.
add_library(onral_plan STATIC
  pomdp.cc cassandra_format.cc itrs_reward.cc onral_model.cc belief.cc alpha_vectors.cc simulator.cc)
target_include_directories(onral_plan PUBLIC ${CMAKE_SOURCE_DIR})
target_link_libraries(onral_plan PUBLIC onral_common onral_learn_core)
add_subdirectory(solver)

if(ONRAL_BUILD_PLAN)
  onral_tool(onral-plan tools/onral_plan.cc LIBS onral_plan)
endif()
# The On-RAL loop and its experiments: needs the learn stage proper.
if(TARGET onral_learn)
  add_subdirectory(experiment)
endif()
