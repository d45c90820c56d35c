if(TARGET onral_extract)
  onral_test(extract_test
    SOURCES surf_test.cc color_histogram_test.cc optical_flow_test.cc audio_spectrum_test.cc
            time_series_test.cc fpfh_shape_test.cc visual_words_test.cc recordings_test.cc image_test.cc
    LIBS onral_extract)
  # Our PNG and JPEG reading against OpenCV's, on files libpng writes.
  find_package(OpenCV REQUIRED COMPONENTS core imgproc imgcodecs)
  find_package(PNG REQUIRED)
  find_package(ZLIB REQUIRED)
  onral_test(extract_image_decoders_test SOURCES image_decoders_test.cc
    LIBS onral_extract ${OpenCV_LIBS} PNG::PNG ZLIB::ZLIB)
endif()
