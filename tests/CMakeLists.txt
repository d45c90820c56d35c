# One folder per stage; each guards itself on the targets it needs.
add_subdirectory(common)
foreach(dir import extract learn plan synth pipeline session)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${dir}/CMakeLists.txt)
    add_subdirectory(${dir})
  endif()
endforeach()
# The figure blocks of docs/ and README.md rerun and compared (scripts/docs_check.py, `make
# docs-check`); needs the published datasets (DATA_DIR), skipped without them.
find_program(ONRAL_DOCS_PYTHON3 python3)
if(ONRAL_DOCS_PYTHON3 AND TARGET onral-import AND TARGET onral-learn)
  add_test(NAME docs_check_test
           COMMAND bash -c "exec python3 '${CMAKE_SOURCE_DIR}/scripts/docs_check.py' --source '${CMAKE_SOURCE_DIR}' --bin '${CMAKE_BINARY_DIR}/bin' --data-dir \"\${DATA_DIR:-${CMAKE_SOURCE_DIR}/../shared/datasets}\" --work '${CMAKE_BINARY_DIR}/test_tmp/docs_check'")
  set_tests_properties(docs_check_test PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 3000 LABELS pipeline)
endif()
