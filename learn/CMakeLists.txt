# Light core: the observation-model file (Theta), which plan reads.
add_library(onral_learn_core STATIC observation_model.cc)
target_include_directories(onral_learn_core PUBLIC ${CMAKE_SOURCE_DIR})
target_link_libraries(onral_learn_core PUBLIC onral_common)

if(ONRAL_BUILD_LEARN AND EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/learn.cmake)
  include(${CMAKE_CURRENT_SOURCE_DIR}/learn.cmake)
endif()
