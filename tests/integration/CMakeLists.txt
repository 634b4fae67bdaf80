# Tests in tests/integration/ (see tests/CMakeLists.txt for ecompass_add_test).
