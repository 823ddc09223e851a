add_library(mavcore_common INTERFACE)
add_library(mavcore::common ALIAS mavcore_common)
target_include_directories(mavcore_common INTERFACE ${PROJECT_SOURCE_DIR}/cpp)
target_link_libraries(mavcore_common INTERFACE Eigen3::Eigen)
