# Core of the stage: the feature-table contract and the importers of published datasets.
# These need no OpenCV/PCL, so learn and plan can build on them alone.
add_library(onral_extract_core STATIC feature_table.cc dataset_import.cc)
target_include_directories(onral_extract_core PUBLIC ${CMAKE_SOURCE_DIR})
target_link_libraries(onral_extract_core PUBLIC onral_common)
onral_tool(onral-import tools/onral_import.cc LIBS onral_extract_core)

# The extractors from raw recordings (OpenCV, PCL, libsndfile, FFTW).
if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/extractors.cmake)
  include(${CMAKE_CURRENT_SOURCE_DIR}/extractors.cmake)
endif()
