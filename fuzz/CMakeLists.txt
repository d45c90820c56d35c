# libFuzzer targets, one per file parser (docs/fuzzing.md). Configured by `make fuzz` in
# build-fuzz/ with clang and -DONRAL_FUZZ=ON; each target is fuzz/fuzz_<parser>.cc.
# Without ONRAL_FUZZ (the test build), one binary fuzz_replay holds every target and ctest
# replays each target's seeds and saved crashes through it.
set(ONRAL_FUZZ_ALL fuzz_csv:onral_common fuzz_cassandra:onral_plan fuzz_alpha:onral_plan
    fuzz_costs:onral_plan fuzz_feature_table:onral_extract_core
    fuzz_observation_model:onral_learn_core fuzz_experiment_config:onral_experiment
    fuzz_svm_model:onral_learn fuzz_fusion:onral_learn fuzz_wav:onral_extract
    fuzz_signal_csv:onral_extract fuzz_time_series:onral_extract fuzz_pcd:onral_extract
    fuzz_image:onral_extract fuzz_session_state:onral_session
    fuzz_session_request:onral_session)
if(NOT ONRAL_FUZZ)
  set(sources replay_main.cc)
  set(libs)
  set(names)
  set(inc "")
  foreach(entry ${ONRAL_FUZZ_ALL})
    string(REPLACE ":" ";" parts ${entry})
    list(GET parts 0 name)
    list(GET parts 1 lib)
    if(TARGET ${lib})
      list(APPEND sources ${name}.cc)
      list(APPEND libs ${lib})
      list(APPEND names ${name})
      set_source_files_properties(${name}.cc PROPERTIES
        COMPILE_DEFINITIONS "LLVMFuzzerTestOneInput=OnralFuzz_${name}")
      string(APPEND inc "ONRAL_FUZZ_TARGET(${name})\n")
    endif()
  endforeach()
  file(GENERATE OUTPUT ${CMAKE_CURRENT_BINARY_DIR}/fuzz_replay_targets.inc CONTENT "${inc}")
  add_executable(fuzz_replay ${sources})
  list(REMOVE_DUPLICATES libs)
  target_link_libraries(fuzz_replay PRIVATE ${libs})
  target_include_directories(fuzz_replay PRIVATE ${CMAKE_SOURCE_DIR} ${CMAKE_CURRENT_BINARY_DIR})
  foreach(name ${names})
    set(inputs ${CMAKE_CURRENT_SOURCE_DIR}/corpus/${name})
    if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/regressions/${name})
      list(APPEND inputs ${CMAKE_CURRENT_SOURCE_DIR}/regressions/${name})
    endif()
    add_test(NAME ${name}_replay COMMAND fuzz_replay ${name} ${inputs})
  endforeach()
  return()
endif()

if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
  message(FATAL_ERROR "ONRAL_FUZZ needs clang (libFuzzer): CXX=clang++-14 cmake ... -DONRAL_FUZZ=ON")
endif()

# UB aborts instead of printing and going on, so the fuzzer records it as a crash.
set(ONRAL_FUZZ_SANITIZE address,undefined)
set(ONRAL_FUZZ_FLAGS -fno-sanitize-recover=undefined -fno-omit-frame-pointer)

# The project's libraries get coverage instrumentation and the sanitizers, but no fuzzer main.
foreach(lib onral_common onral_extract_core onral_extract onral_learn_core onral_learn onral_plan
            onral_experiment onral_session)
  if(TARGET ${lib})
    target_compile_options(${lib} PRIVATE -fsanitize=fuzzer-no-link,${ONRAL_FUZZ_SANITIZE} ${ONRAL_FUZZ_FLAGS})
  endif()
endforeach()

set(ONRAL_FUZZ_TARGETS)
# onral_fuzz(NAME LIBS libs...): fuzz/NAME.cc as a libFuzzer binary in build-fuzz/fuzz/, built
# only when all its libraries are (a stage switched off drops its targets).
function(onral_fuzz name)
  cmake_parse_arguments(ARG "" "" "LIBS" ${ARGN})
  foreach(lib ${ARG_LIBS})
    if(NOT TARGET ${lib})
      message(STATUS "fuzz: ${name} skipped (no ${lib})")
      return()
    endif()
  endforeach()
  add_executable(${name} ${name}.cc)
  target_compile_options(${name} PRIVATE -fsanitize=fuzzer,${ONRAL_FUZZ_SANITIZE} ${ONRAL_FUZZ_FLAGS})
  target_link_options(${name} PRIVATE -fsanitize=fuzzer,${ONRAL_FUZZ_SANITIZE})
  target_link_libraries(${name} PRIVATE ${ARG_LIBS})
  target_include_directories(${name} PRIVATE ${CMAKE_SOURCE_DIR})
  set_target_properties(${name} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/fuzz)
  set(ONRAL_FUZZ_TARGETS ${ONRAL_FUZZ_TARGETS} ${name} PARENT_SCOPE)
endfunction()

onral_fuzz(fuzz_csv LIBS onral_common)
onral_fuzz(fuzz_cassandra LIBS onral_plan)
onral_fuzz(fuzz_alpha LIBS onral_plan)
onral_fuzz(fuzz_costs LIBS onral_plan)
onral_fuzz(fuzz_feature_table LIBS onral_extract_core)
onral_fuzz(fuzz_observation_model LIBS onral_learn_core)
onral_fuzz(fuzz_experiment_config LIBS onral_experiment)
onral_fuzz(fuzz_svm_model LIBS onral_learn)
onral_fuzz(fuzz_fusion LIBS onral_learn)
onral_fuzz(fuzz_wav LIBS onral_extract)
onral_fuzz(fuzz_signal_csv LIBS onral_extract)
onral_fuzz(fuzz_time_series LIBS onral_extract)
onral_fuzz(fuzz_pcd LIBS onral_extract)
onral_fuzz(fuzz_image LIBS onral_extract)
onral_fuzz(fuzz_session_state LIBS onral_session)
onral_fuzz(fuzz_session_request LIBS onral_session)

# The list `make fuzz` (scripts/fuzz.sh) runs, and one target that builds them all.
string(REPLACE ";" "\n" ONRAL_FUZZ_LIST "${ONRAL_FUZZ_TARGETS}")
file(WRITE ${CMAKE_BINARY_DIR}/fuzz/targets.txt "${ONRAL_FUZZ_LIST}\n")
add_custom_target(fuzz_all DEPENDS ${ONRAL_FUZZ_TARGETS})
