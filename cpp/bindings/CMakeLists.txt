# The one extension module, mavcore._core: one binding file per C++ area.
# Add an area's binding file to this list, one line each.
pybind11_add_module(_core
  module.cc
  features.cc
  mapping.cc
  planning.cc
  servo.cc
  slam.cc
  remote.cc
)
target_link_libraries(_core PRIVATE mavcore::core)
target_compile_definitions(_core PRIVATE MAVCORE_VERSION="${PROJECT_VERSION}"
  MAVCORE_OPENCV_VERSION="${OpenCV_VERSION}" MAVCORE_CERES_VERSION="${Ceres_VERSION}"
  MAVCORE_OCTOMAP_VERSION="${octomap_VERSION}" MAVCORE_VISP_VERSION="${VISP_VERSION}"
  MAVCORE_EIGEN_VERSION="${Eigen3_VERSION}")
install(TARGETS _core LIBRARY DESTINATION mavcore)

# Type stubs (_core.pyi) from the built module, when pybind11-stubgen is available.
# numpy must be importable too: without it the stub generator (with
# --ignore-all-errors) silently leaves out `import numpy` and every array annotation
# names an undefined module (a fresh venv that gets numpy only after the build).
execute_process(COMMAND ${Python_EXECUTABLE} -c "import pybind11_stubgen"
                RESULT_VARIABLE MAVCORE_NO_STUBGEN OUTPUT_QUIET ERROR_QUIET)
execute_process(COMMAND ${Python_EXECUTABLE} -c "import numpy"
                RESULT_VARIABLE MAVCORE_NO_NUMPY OUTPUT_QUIET ERROR_QUIET)
if(MAVCORE_NO_STUBGEN EQUAL 0 AND NOT MAVCORE_NO_NUMPY EQUAL 0)
  message(WARNING "numpy is not importable by ${Python_EXECUTABLE}: _core.pyi is not "
                  "generated (install numpy before building)")
endif()
if(MAVCORE_NO_STUBGEN EQUAL 0 AND MAVCORE_NO_NUMPY EQUAL 0)
  set(MAVCORE_STUB_DIR ${CMAKE_CURRENT_BINARY_DIR}/stubs)
  add_custom_command(TARGET _core POST_BUILD
    COMMAND ${CMAKE_COMMAND} -E env PYTHONPATH=$<TARGET_FILE_DIR:_core>
            ${Python_EXECUTABLE} -m pybind11_stubgen _core --output-dir ${MAVCORE_STUB_DIR}
            --ignore-all-errors
    COMMENT "Generating _core.pyi")
  install(FILES ${MAVCORE_STUB_DIR}/_core.pyi DESTINATION mavcore OPTIONAL)
  if(MAVCORE_INPLACE)
    add_custom_command(TARGET _core POST_BUILD
      COMMAND ${CMAKE_COMMAND} -E copy ${MAVCORE_STUB_DIR}/_core.pyi ${PROJECT_SOURCE_DIR}/python/mavcore/)
  endif()
endif()

if(MAVCORE_INPLACE)
  add_custom_command(TARGET _core POST_BUILD
    COMMAND ${CMAKE_COMMAND} -E copy $<TARGET_FILE:_core> ${PROJECT_SOURCE_DIR}/python/mavcore/
    COMMENT "Copying _core into python/mavcore")
endif()
