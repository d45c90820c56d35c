# The live session: end to end with the synthetic robot (SIGKILL and restart included), and the
# example client's tests; both run the real binaries. Their timeouts leave room for a machine
# several times slower than a loaded 2-core one: the tests themselves stop by counts.
find_program(ONRAL_SESSION_PYTHON3 python3)
if(TARGET onral-session AND TARGET onral-synth AND ONRAL_SESSION_PYTHON3)
  add_test(NAME session_e2e_test
           COMMAND python3 ${CMAKE_CURRENT_SOURCE_DIR}/session_e2e_test.py ${CMAKE_SOURCE_DIR}
                   ${CMAKE_BINARY_DIR}/bin ${CMAKE_BINARY_DIR}/test_tmp/session_e2e)
  set_tests_properties(session_e2e_test PROPERTIES TIMEOUT 3600 LABELS pipeline)
  add_test(NAME session_client_test
           COMMAND python3 ${CMAKE_SOURCE_DIR}/examples/test_onral_client.py ${CMAKE_SOURCE_DIR}
                   ${CMAKE_BINARY_DIR}/bin ${CMAKE_BINARY_DIR}/test_tmp/session_client)
  set_tests_properties(session_client_test PROPERTIES TIMEOUT 600 LABELS pipeline)
endif()
if(TARGET onral_session AND TARGET onral_synth)
  onral_test(session_choice_test SOURCES session_choice_test.cc LIBS onral_session onral_synth)
endif()
