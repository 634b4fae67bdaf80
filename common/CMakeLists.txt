# ecompass_common: header-only vocabulary every library may use (no DDS, no CAN, no Eigen):
# Expected<T>, the one error-return shape (include/ecompass/expected.hpp).
add_library(ecompass_common INTERFACE)
target_include_directories(ecompass_common INTERFACE ${CMAKE_CURRENT_SOURCE_DIR}/include)
