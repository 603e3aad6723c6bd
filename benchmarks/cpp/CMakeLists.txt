# Kernel benchmark for the embedded target: the hot kernels compiled twice, as the core compiles them
# (NEON intrinsics + GCC's vectoriser) and as portable scalar code (-DHOLOSCENE_NO_NEON, vectoriser off),
# into two executables run side by side by benchmarks/aarch64_kernels.py (under qemu when cross-built).
# The NEON build also writes GCC's vectorisation report (vectorized loops per kernel file) to
# vectorize-<file>.txt in the build folder.
cmake_minimum_required(VERSION 3.18)
project(holoscene_kernel_bench LANGUAGES CXX)
set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release)
endif()
find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(OpenCV 4 REQUIRED COMPONENTS core)
find_package(OpenMP REQUIRED COMPONENTS CXX)

set(ROOT ${CMAKE_CURRENT_SOURCE_DIR}/../..)
set(KERNEL_SOURCES
  ${ROOT}/cpp/src/stereo/sgm_census.cpp ${ROOT}/cpp/src/stereo/sgm_aggregate.cpp
  ${ROOT}/cpp/src/stereo/sgm_aggregate_avx512.cpp ${ROOT}/cpp/src/stereo/sgm_cpu.cpp
  ${ROOT}/cpp/src/grid/occupancy_grid.cpp ${ROOT}/cpp/src/grid/sensor_model.cpp
  ${ROOT}/cpp/src/registration/kdtree2d.cpp ${ROOT}/cpp/src/core/threads.cpp)

foreach(variant neon scalar)
  add_executable(bench_kernels_${variant} bench_kernels.cpp ${KERNEL_SOURCES})
  target_include_directories(bench_kernels_${variant} PRIVATE ${ROOT}/cpp/include ${ROOT}/cpp/src)
  target_link_libraries(bench_kernels_${variant} PRIVATE Eigen3::Eigen ${OpenCV_LIBS} OpenMP::OpenMP_CXX)
  target_compile_options(bench_kernels_${variant} PRIVATE -O3 -ffp-contract=off
    $<$<STREQUAL:${CMAKE_SYSTEM_PROCESSOR},aarch64>:-U__ARM_FEATURE_FMA>)  # as the core (CMakeLists.txt)
  # fixed addresses (no PIE) so that the instruction counts of one run compare with another's
  target_link_options(bench_kernels_${variant} PRIVATE -no-pie)
  set_target_properties(bench_kernels_${variant} PROPERTIES POSITION_INDEPENDENT_CODE OFF)
endforeach()
target_compile_definitions(bench_kernels_scalar PRIVATE HOLOSCENE_NO_NEON HOLOSCENE_PORTABLE)
target_compile_options(bench_kernels_scalar PRIVATE -fno-tree-vectorize -fno-tree-slp-vectorize)
target_compile_definitions(bench_kernels_neon PRIVATE HOLOSCENE_PORTABLE)  # no x86 intrinsics when built on x86
foreach(src stereo/sgm_census stereo/sgm_aggregate grid/occupancy_grid registration/kdtree2d)
  get_filename_component(name ${src} NAME)
  set_source_files_properties(${ROOT}/cpp/src/${src}.cpp PROPERTIES COMPILE_OPTIONS
    "$<$<STREQUAL:$<TARGET_PROPERTY:NAME>,bench_kernels_neon>:-fopt-info-vec-optimized=${CMAKE_CURRENT_BINARY_DIR}/vectorize-${name}.txt>")
endforeach()
