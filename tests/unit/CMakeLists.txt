# Tests in tests/unit/ (see tests/CMakeLists.txt for ecompass_add_test).
