# onral_test(NAME SOURCES... LIBS libs...): one GoogleTest binary registered with ctest.
# Tests get ONRAL_TEST_TMP (a scratch folder inside the build tree) as an environment variable
# and ONRAL_SOURCE_DIR / ONRAL_BINARY_DIR as compile definitions; the published datasets are
# found through DATA_DIR or else ONRAL_SOURCE_DIR/../shared/datasets (tests skip without them).
function(onral_test name)
  cmake_parse_arguments(ARG "" "" "SOURCES;LIBS" ${ARGN})
  add_executable(${name} ${ARG_SOURCES})
  target_link_libraries(${name} PRIVATE ${ARG_LIBS} GTest::gtest GTest::gtest_main)
  target_include_directories(${name} PRIVATE ${CMAKE_SOURCE_DIR})
  target_compile_definitions(${name} PRIVATE
    ONRAL_SOURCE_DIR="${CMAKE_SOURCE_DIR}"
    ONRAL_BINARY_DIR="${CMAKE_BINARY_DIR}")
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60
    PROPERTIES ENVIRONMENT "ONRAL_TEST_TMP=${CMAKE_BINARY_DIR}/test_tmp")
endfunction()

# onral_tool(NAME SOURCE LIBS libs...): a thin command-line binary.
function(onral_tool name source)
  cmake_parse_arguments(ARG "" "" "LIBS" ${ARGN})
  add_executable(${name} ${source})
  target_link_libraries(${name} PRIVATE ${ARG_LIBS} onral_common)
  set_target_properties(${name} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)
endfunction()

# onral_bench(NAME SOURCES... LIBS libs...): a benchmark binary, run by `make bench`.
function(onral_bench name)
  cmake_parse_arguments(ARG "" "" "SOURCES;LIBS" ${ARGN})
  add_executable(${name} ${ARG_SOURCES})
  target_link_libraries(${name} PRIVATE ${ARG_LIBS} onral_common)
  target_compile_definitions(${name} PRIVATE ONRAL_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
  set_target_properties(${name} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bench)
endfunction()
