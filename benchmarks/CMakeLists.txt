# Google Benchmark programs for the C++ hot paths; each prints a table.
function(mavcore_add_benchmark name)
  add_executable(${name} ${ARGN})
  target_link_libraries(${name} PRIVATE mavcore::core benchmark::benchmark)
endfunction()

mavcore_add_benchmark(bench_corners bench_corners.cc)
# bench_corners reads the frames of the generated sequences (PNG).
find_package(OpenCV REQUIRED COMPONENTS imgcodecs)
target_link_libraries(bench_corners PRIVATE opencv_imgcodecs)
mavcore_add_benchmark(bench_slam bench_slam.cc)
target_link_libraries(bench_slam PRIVATE mavcore_slam_testing)
mavcore_add_benchmark(bench_mapping bench_mapping.cc)
# Map merging: two ~200-keyframe room maps built, saved and merged (prints tables).
mavcore_add_benchmark(bench_merge bench_merge.cc)
target_link_libraries(bench_merge PRIVATE mavcore_slam_testing)
