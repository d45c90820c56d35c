# The generator of synthetic raw recordings (data/synth/README.md). The downloader
# (download.sh, datasets.sha256) needs no build.
if(ONRAL_BUILD_SYNTH)
  find_package(OpenCV REQUIRED COMPONENTS core imgproc imgcodecs)
  find_package(PkgConfig REQUIRED)
  pkg_check_modules(SNDFILE REQUIRED IMPORTED_TARGET sndfile)

  add_library(onral_synth STATIC
    synth/random.cc
    synth/object_properties.cc
    synth/behavior_motion.cc
    synth/proprioception.cc
    synth/audio_synthesis.cc
    synth/camera_frames.cc
    synth/point_cloud.cc
    synth/synth_config.cc
    synth/recording_generator.cc)
  target_include_directories(onral_synth PUBLIC ${CMAKE_SOURCE_DIR})
  target_link_libraries(onral_synth
    PUBLIC onral_common
    PRIVATE ${OpenCV_LIBS} PkgConfig::SNDFILE nlohmann_json::nlohmann_json Threads::Threads)
  target_include_directories(onral_synth PRIVATE ${OpenCV_INCLUDE_DIRS})

  onral_tool(onral-synth synth/tools/onral_synth.cc LIBS onral_synth)
endif()
