cmake_minimum_required(VERSION 3.25)
project(onral VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

# Each stage can be switched off, so one stage builds while another is being reworked.
option(ONRAL_BUILD_EXTRACT "Build the extract stage" ON)
option(ONRAL_BUILD_LEARN "Build the learn stage" ON)
option(ONRAL_BUILD_PLAN "Build the plan stage" ON)
option(ONRAL_BUILD_SYNTH "Build the synthetic recordings generator" ON)
option(ONRAL_BUILD_TESTS "Build the GoogleTest suites" ON)
option(ONRAL_BUILD_BENCH "Build the benchmarks" ON)
option(ONRAL_FUZZ "Build the libFuzzer targets in fuzz/ (clang only, docs/fuzzing.md)" OFF)

add_compile_options(-Wall -Wextra -Wno-unused-parameter)

# Sanitizers for every target, e.g. -DONRAL_SANITIZE=address,undefined (`make test-sanitize`).
# UBSan does not recover, so undefined behaviour fails the test that hits it.
set(ONRAL_SANITIZE "" CACHE STRING "Sanitizers to build with (-fsanitize=...), e.g. address,undefined; empty: none")
if(ONRAL_SANITIZE)
  add_compile_options(-fsanitize=${ONRAL_SANITIZE} -fno-omit-frame-pointer -fno-sanitize-recover=all)
  add_link_options(-fsanitize=${ONRAL_SANITIZE})
  # Under ASan Eigen stops trusting malloc's alignment and frees through its own header, but
  # the system PCL (not sanitized) allocates Eigen storage with plain malloc: keep malloc.
  add_compile_definitions(EIGEN_MALLOC_ALREADY_ALIGNED=1)
endif()

find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(nlohmann_json REQUIRED)
find_package(CLI11 REQUIRED)
find_package(Threads REQUIRED)

# The code version recorded in every artefact's provenance.
execute_process(COMMAND git describe --always --dirty --abbrev=12
                WORKING_DIRECTORY ${CMAKE_SOURCE_DIR}
                OUTPUT_VARIABLE ONRAL_GIT_VERSION OUTPUT_STRIP_TRAILING_WHITESPACE
                ERROR_QUIET)
if(NOT ONRAL_GIT_VERSION)
  set(ONRAL_GIT_VERSION "unknown")
endif()

include(cmake/onral_helpers.cmake)

if(ONRAL_BUILD_TESTS)
  enable_testing()
  find_package(GTest REQUIRED)
  include(GoogleTest)
endif()
if(ONRAL_BUILD_BENCH)
  find_package(benchmark REQUIRED)
endif()

# Every stage folder is always added: its light core (file formats) always builds, its heavy
# parts only when its ONRAL_BUILD_<STAGE> option is on.
add_subdirectory(common)
foreach(stage extract learn plan data session)
  if(EXISTS ${CMAKE_SOURCE_DIR}/${stage}/CMakeLists.txt)
    add_subdirectory(${stage})
  endif()
endforeach()
if(ONRAL_BUILD_BENCH)
  add_subdirectory(bench)
endif()
if(ONRAL_BUILD_TESTS)
  add_subdirectory(tests)
  # The end-to-end runs of the tools on generated data: `ctest -LE pipeline` leaves them out.
  if(EXISTS ${CMAKE_SOURCE_DIR}/tests/pipeline/CMakeLists.txt)
    set_property(DIRECTORY tests/pipeline APPEND PROPERTY LABELS pipeline)
  endif()
endif()
if(ONRAL_FUZZ OR ONRAL_BUILD_TESTS)
  add_subdirectory(fuzz)
endif()
