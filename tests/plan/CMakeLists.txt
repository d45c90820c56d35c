if(TARGET onral_plan)
  onral_test(plan_cassandra_format_test SOURCES cassandra_format_test.cc LIBS onral_plan)
  onral_test(plan_pomdp_test SOURCES pomdp_test.cc LIBS onral_plan)
  onral_test(plan_onral_model_test SOURCES onral_model_test.cc LIBS onral_plan)
  onral_test(plan_alpha_vectors_test SOURCES alpha_vectors_test.cc LIBS onral_plan)
  onral_test(plan_simulator_test SOURCES simulator_test.cc LIBS onral_plan)
endif()
if(TARGET onral-plan)
  # build, solve and simulate end to end (the bounds checked with python3).
  find_program(ONRAL_PLAN_PYTHON3 python3)
  if(ONRAL_PLAN_PYTHON3)
    add_test(NAME onral_plan_cli_test
             COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/onral_plan_cli_test.sh $<TARGET_FILE:onral-plan>
                     ${CMAKE_BINARY_DIR}/test_tmp/onral_plan_cli)
  endif()
  # onral-plan rejects a bad --threads or --relaxation-bits with a message naming the option,
  # and a non-zero exit.
  add_test(NAME onral_plan_rejects_bad_threads
           COMMAND bash -c "out=$($<TARGET_FILE:onral-plan> solve /dev/null --threads -1 2>&1); rc=$?; echo \"$out\"; [ $rc -ne 0 ] && echo \"$out\" | grep -q -- '--threads: Value -1 not in range 0 to 256'")
  add_test(NAME onral_plan_rejects_bad_relaxation_bits
           COMMAND bash -c "out=$($<TARGET_FILE:onral-plan> solve /dev/null --relaxation-bits 5 2>&1); rc=$?; echo \"$out\"; [ $rc -ne 0 ] && echo \"$out\" | grep -q -- '--relaxation-bits: Value 5 not in range 1 to 4'")
endif()
add_subdirectory(solver)
add_subdirectory(experiment)
