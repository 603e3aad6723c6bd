cmake_minimum_required(VERSION 3.18)
# C is enabled because PCL's config pulls in VTK, whose config needs MPI's C component.
project(holoscene VERSION 0.1.0 LANGUAGES C CXX)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)

# Default (not forced) build type: Release.
get_property(_multi_config GLOBAL PROPERTY GENERATOR_IS_MULTI_CONFIG)
if(NOT _multi_config AND NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

if(SKBUILD)
  set(_python_default ON)
  set(_tests_default OFF)
  set(_shared_default OFF)  # the wheel links a static PIC core into the extension
else()
  set(_python_default OFF)
  set(_tests_default ${PROJECT_IS_TOP_LEVEL})
  set(_shared_default ON)   # embedded C++ consumers link a shared core; PCL stays hidden inside it
endif()
option(HOLOSCENE_BUILD_PYTHON "Build the pybind11 extension holoscene._core" ${_python_default})
option(HOLOSCENE_BUILD_TESTS "Build the gtest suite" ${_tests_default})
option(HOLOSCENE_INPLACE "Put the extension into python/holoscene (development builds)" OFF)
option(HOLOSCENE_NATIVE "Compile for this machine's CPU (-march=native)" OFF)
option(BUILD_SHARED_LIBS "Build holoscene::core as a shared library" ${_shared_default})
# Non-x86 CPUs get the portable kernels only; this option builds that configuration on x86 so that
# `make test` can check it (HOLOSCENE_PORTABLE leaves out every x86 intrinsic and run-time dispatch).
option(HOLOSCENE_PORTABLE "Leave out the x86 SIMD kernels, as on other CPUs (to test that build)" OFF)
# PCL has no co-installable arm64 package on Debian, so the embedded (aarch64) build leaves it out;
# the Python package needs it (docs/embedded.md lists what exists without it).
option(HOLOSCENE_WITH_PCL "Build the point-cloud code that needs PCL" ON)
if(HOLOSCENE_BUILD_PYTHON AND NOT HOLOSCENE_WITH_PCL)
  message(FATAL_ERROR "HOLOSCENE_BUILD_PYTHON needs HOLOSCENE_WITH_PCL=ON (the Python package uses the point-cloud module)")
endif()

# ---- dependencies (all from Debian) ------------------------------------------------------------
find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(OpenCV 4 REQUIRED COMPONENTS core imgproc calib3d features2d objdetect ml dnn)
find_package(octomap REQUIRED)
find_package(apriltag REQUIRED)
if(HOLOSCENE_WITH_PCL)
  find_package(PCL 1.10 REQUIRED COMPONENTS common kdtree search filters sample_consensus segmentation)
endif()
find_package(OpenMP REQUIRED COMPONENTS CXX)

# ---- the core library ----------------------------------------------------------------------------
# One folder per module under cpp/src; every .cpp there belongs to the core.
file(GLOB_RECURSE HOLOSCENE_SOURCES CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/cpp/src/*.cpp)
include(cmake/pcl_sources.cmake)  # HOLOSCENE_PCL_SOURCES, HOLOSCENE_PCL_MODULES, HOLOSCENE_COMPONENTS
if(NOT HOLOSCENE_WITH_PCL AND HOLOSCENE_PCL_SOURCES)
  list(REMOVE_ITEM HOLOSCENE_SOURCES ${HOLOSCENE_PCL_SOURCES})
endif()
add_library(holoscene_core ${HOLOSCENE_SOURCES})
add_library(holoscene::core ALIAS holoscene_core)
set_target_properties(holoscene_core PROPERTIES
  OUTPUT_NAME holoscene_core
  EXPORT_NAME core
  POSITION_INDEPENDENT_CODE ON
  VERSION ${PROJECT_VERSION}
  SOVERSION ${PROJECT_VERSION_MAJOR})
target_include_directories(holoscene_core PUBLIC
  $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}/cpp/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_compile_features(holoscene_core PUBLIC cxx_std_17)
# Public headers use Eigen and cv::Mat only; OctoMap, AprilTag and PCL stay behind the .cpp files.
target_link_libraries(holoscene_core
  PUBLIC Eigen3::Eigen ${OpenCV_LIBS}
  PRIVATE OpenMP::OpenMP_CXX ${OCTOMAP_LIBRARIES} apriltag::apriltag ${PCL_LIBRARIES})
target_include_directories(holoscene_core SYSTEM PRIVATE ${OCTOMAP_INCLUDE_DIRS} ${PCL_INCLUDE_DIRS})
target_include_directories(holoscene_core SYSTEM PUBLIC $<BUILD_INTERFACE:${OpenCV_INCLUDE_DIRS}>)
# RGB-D odometry (cpp/src/rgbd) uses OpenCV's contrib rgbd module when it is installed (libopencv-contrib-dev).
if(TARGET opencv_rgbd)
  target_link_libraries(holoscene_core PRIVATE opencv_rgbd)
  target_compile_definitions(holoscene_core PRIVATE HOLOSCENE_WITH_OPENCV_RGBD)
endif()
target_compile_definitions(holoscene_core PRIVATE ${PCL_DEFINITIONS}
  HOLOSCENE_OCTOMAP_VERSION="${octomap_VERSION}" HOLOSCENE_WITH_PCL=$<BOOL:${HOLOSCENE_WITH_PCL}>)
if(CMAKE_CXX_COMPILER_ID MATCHES "GNU|Clang")
  # Bit-identical floats on x86 and aarch64 (docs/embedded.md): GCC fuses a * b + c into FMA by default in
  # C++ on CPUs that have it (aarch64, x86-64-v3 clones, -march=native), which changes rounding; and on
  # aarch64 Eigen picks its FMA intrinsics from __ARM_FEATURE_FMA. The tests use the same options.
  set(HOLOSCENE_FP_OPTIONS -ffp-contract=off)
  # (HOLOSCENE_NATIVE on an FMA CPU keeps Eigen's FMA: Eigen refuses AVX-512 without it.)
  if(CMAKE_SYSTEM_PROCESSOR MATCHES "^(aarch64|arm64|ARM64)$")
    list(APPEND HOLOSCENE_FP_OPTIONS -U__ARM_FEATURE_FMA)
  endif()
  target_compile_options(holoscene_core PRIVATE -Wall -Wextra -Wno-unused-parameter ${HOLOSCENE_FP_OPTIONS}
    $<$<CONFIG:Release>:-O3>)
  if(HOLOSCENE_NATIVE)
    target_compile_options(holoscene_core PRIVATE -march=native)
  endif()
endif()
if(HOLOSCENE_PORTABLE)
  target_compile_definitions(holoscene_core PRIVATE HOLOSCENE_PORTABLE)
endif()

# ---- Python extension ----------------------------------------------------------------------------
if(HOLOSCENE_BUILD_PYTHON)
  find_package(Python 3.8 REQUIRED COMPONENTS Interpreter Development.Module)
  if(NOT pybind11_DIR)
    execute_process(COMMAND ${Python_EXECUTABLE} -m pybind11 --cmakedir
      OUTPUT_VARIABLE pybind11_DIR OUTPUT_STRIP_TRAILING_WHITESPACE ERROR_QUIET)
  endif()
  find_package(pybind11 CONFIG REQUIRED)
  file(GLOB HOLOSCENE_BINDINGS CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/bindings/*.cpp)
  pybind11_add_module(_core MODULE ${HOLOSCENE_BINDINGS})
  target_link_libraries(_core PRIVATE holoscene::core)
  target_include_directories(_core PRIVATE ${PROJECT_SOURCE_DIR}/bindings)
  if(HOLOSCENE_INPLACE)
    set_target_properties(_core PROPERTIES LIBRARY_OUTPUT_DIRECTORY ${PROJECT_SOURCE_DIR}/python/holoscene)
  endif()
  install(TARGETS _core LIBRARY DESTINATION holoscene COMPONENT python)
endif()

# ---- tests ---------------------------------------------------------------------------------------
if(HOLOSCENE_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests/cpp)
endif()

# ---- install + export for find_package(holoscene) (skipped inside a wheel build) ----------------
if(NOT SKBUILD)
  include(GNUInstallDirs)
  include(CMakePackageConfigHelpers)
  set_target_properties(holoscene_core PROPERTIES INSTALL_RPATH "$ORIGIN")
  install(TARGETS holoscene_core EXPORT holosceneTargets
    LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR}
    ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
    RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR}
    INCLUDES DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
  set(_pcl_header_excludes)
  if(NOT HOLOSCENE_WITH_PCL)
    foreach(_mod ${HOLOSCENE_PCL_MODULES})
      list(APPEND _pcl_header_excludes PATTERN ${_mod} EXCLUDE)
    endforeach()
  endif()
  install(DIRECTORY cpp/include/holoscene DESTINATION ${CMAKE_INSTALL_INCLUDEDIR} ${_pcl_header_excludes})
  install(EXPORT holosceneTargets NAMESPACE holoscene:: FILE holoscene-targets.cmake
    DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/holoscene)
  configure_package_config_file(cmake/holoscene-config.cmake.in
    ${PROJECT_BINARY_DIR}/holoscene-config.cmake
    INSTALL_DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/holoscene)
  write_basic_package_version_file(${PROJECT_BINARY_DIR}/holoscene-config-version.cmake
    COMPATIBILITY SameMajorVersion)
  install(FILES ${PROJECT_BINARY_DIR}/holoscene-config.cmake
    ${PROJECT_BINARY_DIR}/holoscene-config-version.cmake
    DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/holoscene)
endif()
