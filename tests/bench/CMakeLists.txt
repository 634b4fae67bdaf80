# Tests in tests/bench/ (see tests/CMakeLists.txt for ecompass_add_test).
