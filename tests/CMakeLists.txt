# One folder per stage; each guards itself on the targets it needs.
add_subdirectory(common)
foreach(dir import extract learn plan synth pipeline)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${dir}/CMakeLists.txt)
    add_subdirectory(${dir})
  endif()
endforeach()
