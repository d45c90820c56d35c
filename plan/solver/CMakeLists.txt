# The point-based solver behind plan/solver.h (namespace solver_internal), part of onral_plan.
target_sources(onral_plan PRIVATE
  solver.cc grouped_model.cc initial_bounds.cc backups.cc trial.cc relaxation_bound.cc
  policy_graph.cc graph_pass.cc controller.cc
  background_pass.cc kernels.cc sawtooth.cc vector_store.cc grid_bounds.cc)
