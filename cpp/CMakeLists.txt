# One sub-library per capability folder. Add new areas here, one line each.
add_subdirectory(common)
add_subdirectory(features)
add_subdirectory(mapping)
add_subdirectory(planning)
add_subdirectory(servo)
add_subdirectory(slam)
