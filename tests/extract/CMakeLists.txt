if(TARGET onral_extract)
  onral_test(extract_test
    SOURCES surf_test.cc color_histogram_test.cc optical_flow_test.cc audio_spectrum_test.cc
            time_series_test.cc fpfh_shape_test.cc visual_words_test.cc recordings_test.cc image_test.cc
    LIBS onral_extract)
endif()
