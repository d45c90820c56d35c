# onral_test(NAME SOURCES... LIBS libs...): one GoogleTest binary registered with ctest.
# Tests get ONRAL_TEST_TMP (a scratch folder inside the build tree) as an environment variable
# and ONRAL_SOURCE_DIR / ONRAL_BINARY_DIR as compile definitions; the published datasets are
# found through DATA_DIR or else ONRAL_SOURCE_DIR/../shared/datasets (tests skip without them).
# Every test binary reuses one precompiled header of GoogleTest and the standard headers the
# tests share (parsing gtest.h is most of a small test's compile time); ONRAL_TEST_PCH=OFF
# compiles without it.
option(ONRAL_TEST_PCH "Tests share a precompiled header" ON)
function(onral_test_flags name)
  target_include_directories(${name} PRIVATE ${CMAKE_SOURCE_DIR})
  target_compile_definitions(${name} PRIVATE
    ONRAL_SOURCE_DIR="${CMAKE_SOURCE_DIR}"
    ONRAL_BINARY_DIR="${CMAKE_BINARY_DIR}")
endfunction()
function(onral_test_pch_target)
  if(TARGET onral_test_pch OR NOT ONRAL_TEST_PCH)
    return()
  endif()
  add_library(onral_test_pch STATIC ${CMAKE_SOURCE_DIR}/tests/testing/pch.cc)
  target_link_libraries(onral_test_pch PRIVATE GTest::gtest)
  onral_test_flags(onral_test_pch)
  target_precompile_headers(onral_test_pch PRIVATE
    <gtest/gtest.h> <algorithm> <cmath> <cstdlib> <filesystem> <fstream> <map> <sstream>
    <stdexcept> <string> <vector>)
endfunction()

function(onral_test name)
  cmake_parse_arguments(ARG "" "" "SOURCES;LIBS" ${ARGN})
  onral_test_pch_target()
  add_executable(${name} ${ARG_SOURCES})
  target_link_libraries(${name} PRIVATE ${ARG_LIBS} GTest::gtest GTest::gtest_main)
  onral_test_flags(${name})
  if(ONRAL_TEST_PCH)
    target_precompile_headers(${name} REUSE_FROM onral_test_pch)
  endif()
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
