# End-to-end tests of the tools and the experiment pipeline.
# The golden learning curves of one full CY101 panel run (needs CY101 in DATA_DIR, else skipped).
if(TARGET onral-import AND TARGET onral-learn AND TARGET onral-experiment)
  add_test(NAME experiment_golden_test
           COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/experiment_golden_test.sh ${CMAKE_SOURCE_DIR}
                   ${CMAKE_BINARY_DIR}/bin ${CMAKE_BINARY_DIR}/test_tmp/experiment_golden)
  set_tests_properties(experiment_golden_test PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 1200 LABELS pipeline)
endif()
if(TARGET onral_experiment_fit)
  # make -j2, no work the second time, resume after an interruption (stub binaries, real fit).
  find_program(ONRAL_PYTHON3 python3)
  find_program(ONRAL_GNUPLOT gnuplot)
  if(ONRAL_PYTHON3 AND ONRAL_GNUPLOT)
    # The choice of alpha and beta, the equal-cost count and the pooled reliability diagram.
    add_test(NAME pipeline_scripts_test
             COMMAND ${ONRAL_PYTHON3} ${CMAKE_CURRENT_SOURCE_DIR}/pipeline_scripts_test.py ${CMAKE_SOURCE_DIR})
    # The runs' progress lines and bar, and the run wrapper (local).
    add_test(NAME pipeline_progress_test
             COMMAND ${ONRAL_PYTHON3} ${CMAKE_CURRENT_SOURCE_DIR}/progress_test.py ${CMAKE_SOURCE_DIR})
    add_test(NAME pipeline_cache_test
             COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/pipeline_cache_test.sh ${CMAKE_SOURCE_DIR}
                     $<TARGET_FILE:onral-curve-fit> ${CMAKE_BINARY_DIR}/test_tmp/pipeline_cache)
    # The quick experiments through experiments.mk with the real binaries (needs CY101 in
    # DATA_DIR, which CI sets; without it the test reports itself skipped).
    if(TARGET onral-import AND TARGET onral-learn AND TARGET onral-experiment)
      add_test(NAME experiments_quick_test
               COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/experiments_quick_test.sh ${CMAKE_SOURCE_DIR}
                       ${CMAKE_BINARY_DIR}/bin ${CMAKE_BINARY_DIR}/test_tmp/experiments_quick)
      set_tests_properties(experiments_quick_test PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 1200
                           FIXTURES_SETUP quick_experiments)
      # The same, killed with SIGKILL at several moments and resumed: the same files.
      add_test(NAME experiments_interrupt_test
               COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/experiments_interrupt_test.sh ${CMAKE_SOURCE_DIR}
                       ${CMAKE_BINARY_DIR}/bin ${CMAKE_BINARY_DIR}/test_tmp/experiments_quick/out
                       ${CMAKE_BINARY_DIR}/test_tmp/experiments_interrupt)
      set_tests_properties(experiments_interrupt_test PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 1800
                           FIXTURES_REQUIRED quick_experiments)
    endif()
  endif()
endif()
# The tools' command lines and their errors, with the real binaries.
if(TARGET onral-experiment AND TARGET onral-curve-fit)
  onral_test(experiment_tool_test SOURCES experiment_tool_test.cc)
  add_dependencies(experiment_tool_test onral-experiment onral-curve-fit)
endif()
if(TARGET onral-import AND TARGET onral-extract)
  onral_test(import_extract_tool_test SOURCES import_extract_tool_test.cc LIBS onral_extract)
  add_dependencies(import_extract_tool_test onral-import onral-extract)
endif()
# End to end on generated recordings with the real binaries (tests/pipeline/synth_e2e_test.cc).
if(TARGET onral-synth AND TARGET onral-extract AND TARGET onral-learn AND TARGET onral-experiment)
  onral_test(synth_e2e_test SOURCES synth_e2e_test.cc LIBS onral_common)
  add_dependencies(synth_e2e_test onral-synth onral-extract onral-learn onral-experiment)
endif()
# README.md's own-robot section run as written (its commands are read from README.md).
if(TARGET onral-synth AND TARGET onral-extract AND TARGET onral-learn AND TARGET onral-plan AND TARGET onral-experiment)
  add_test(NAME readme_own_robot_test
           COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/readme_own_robot_test.sh ${CMAKE_SOURCE_DIR}
                   ${CMAKE_BINARY_DIR}/bin ${CMAKE_BINARY_DIR}/test_tmp/readme_own_robot)
  set_tests_properties(readme_own_robot_test PROPERTIES TIMEOUT 1500)
endif()
# docs/session.md's worked transcript: its commands run as written, its requests replayed.
find_program(ONRAL_TRANSCRIPT_PYTHON3 python3)
if(ONRAL_TRANSCRIPT_PYTHON3 AND TARGET onral-session AND TARGET onral-synth AND TARGET onral-extract
   AND TARGET onral-learn)
  add_test(NAME session_doc_transcript_test
           COMMAND ${ONRAL_TRANSCRIPT_PYTHON3} ${CMAKE_CURRENT_SOURCE_DIR}/session_doc_transcript_test.py
                   ${CMAKE_SOURCE_DIR} ${CMAKE_BINARY_DIR}/bin ${CMAKE_BINARY_DIR}/test_tmp/session_doc_transcript)
  set_tests_properties(session_doc_transcript_test PROPERTIES TIMEOUT 600 LABELS pipeline)
endif()
