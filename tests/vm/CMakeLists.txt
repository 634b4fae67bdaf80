# Tests in tests/vm/ (see tests/CMakeLists.txt for ecompass_add_test).
