# Core of the stage: the feature-table contract and the importers of published datasets.
# These need no OpenCV/PCL, so learn and plan can build on them alone.
add_library(onral_extract_core STATIC feature_table.cc dataset_import.cc)
target_include_directories(onral_extract_core PUBLIC ${CMAKE_SOURCE_DIR})
target_link_libraries(onral_extract_core PUBLIC onral_common)
onral_tool(onral-import tools/onral_import.cc LIBS onral_extract_core)

# The extractors from raw recordings (OpenCV, PCL, libsndfile, FFTW).
if(ONRAL_BUILD_EXTRACT)
  find_package(OpenCV 4 REQUIRED COMPONENTS core imgproc imgcodecs videoio video features2d)
  # PCL through its libraries directly: PCLConfig.cmake drags in VTK, whose Debian config
  # wants MPI targets, and adds /usr/include to the include path (breaking #include_next).
  find_path(ONRAL_PCL_INCLUDE_DIR pcl/features/fpfh.h PATH_SUFFIXES pcl-1.13 pcl-1.14 pcl-1.12 REQUIRED)
  set(ONRAL_PCL_LIBRARIES)
  foreach(component common io features kdtree search octree)
    find_library(ONRAL_PCL_${component} pcl_${component} REQUIRED)
    list(APPEND ONRAL_PCL_LIBRARIES ${ONRAL_PCL_${component}})
  endforeach()
  find_package(PkgConfig REQUIRED)
  pkg_check_modules(SNDFILE REQUIRED IMPORTED_TARGET sndfile)
  pkg_check_modules(FFTW3 REQUIRED IMPORTED_TARGET fftw3)
  # PNG and JPEG decoding with our own error handlers (image_decoders.cc).
  find_package(PNG REQUIRED)
  find_package(JPEG REQUIRED)

  add_library(onral_extract STATIC
    image.cc
    image_decoders.cc
    surf.cc
    visual_words.cc
    color_histogram.cc
    optical_flow.cc
    signal.cc
    audio_spectrum.cc
    time_series.cc
    fpfh_shape.cc
    trial_cache.cc
    recordings.cc)
  target_include_directories(onral_extract PUBLIC ${CMAKE_SOURCE_DIR})
  target_link_libraries(onral_extract
    PUBLIC onral_extract_core onral_common
    PRIVATE ${OpenCV_LIBS} PkgConfig::SNDFILE PkgConfig::FFTW3 ${ONRAL_PCL_LIBRARIES} Eigen3::Eigen
            PNG::PNG JPEG::JPEG)
  target_include_directories(onral_extract PRIVATE ${OpenCV_INCLUDE_DIRS})
  # PCL's headers, definitions and flags only for the one unit that wraps it.
  set_source_files_properties(fpfh_shape.cc PROPERTIES INCLUDE_DIRECTORIES "${ONRAL_PCL_INCLUDE_DIR}")
  # The SURF and flow loops are the hot spots.
  set_source_files_properties(surf.cc PROPERTIES COMPILE_OPTIONS "-O3")

  onral_tool(onral-extract tools/onral_extract.cc LIBS onral_extract)
endif()
