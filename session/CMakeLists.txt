# The live On-RAL loop: a session driven one request at a time (docs/session.md), extracting
# each performed trial through extract's cache and retraining through learn's caches.
if(ONRAL_BUILD_EXTRACT AND ONRAL_BUILD_LEARN AND ONRAL_BUILD_PLAN)
  add_library(onral_session STATIC session.cc session_state.cc state_store.cc live_dataset.cc
              generation.cc requests.cc query_steps.cc labelling.cc retraining.cc
              trial_features.cc)
  target_include_directories(onral_session PUBLIC ${CMAKE_SOURCE_DIR})
  target_link_libraries(onral_session PUBLIC onral_experiment onral_extract onral_learn onral_plan onral_common
                        nlohmann_json::nlohmann_json)
  onral_tool(onral-session tools/onral_session.cc LIBS onral_session CLI11::CLI11)
endif()
