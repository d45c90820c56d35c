# The solver: its bounds and policies, its kernels against plain loops, its golden outputs.
if(TARGET onral_plan)
  onral_test(plan_solver_test SOURCES solver_test.cc LIBS onral_plan)
  onral_test(plan_solver_kernels_test SOURCES kernels_test.cc LIBS onral_plan)
  onral_test(plan_solver_golden_test SOURCES golden_test.cc LIBS onral_plan)
  onral_test(plan_solver_parts_test SOURCES parts_test.cc LIBS onral_plan)
endif()
