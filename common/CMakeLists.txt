configure_file(version.cc.in ${CMAKE_CURRENT_BINARY_DIR}/version.cc @ONLY)
add_library(onral_common STATIC
  atomic_file.cc csv.cc format.cc json_strict.cc tool.cc progress.cc ${CMAKE_CURRENT_BINARY_DIR}/version.cc)
target_include_directories(onral_common PUBLIC ${CMAKE_SOURCE_DIR})
target_link_libraries(onral_common PUBLIC CLI11::CLI11 nlohmann_json::nlohmann_json Threads::Threads)
