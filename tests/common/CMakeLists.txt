onral_test(common_test SOURCES csv_test.cc atomic_file_test.cc parallel_test.cc json_strict_test.cc LIBS onral_common)
