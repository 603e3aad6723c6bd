# An application of the installed holoscene C++ core: configure it with the install prefix of holoscene,
#   cmake -S examples/cpp -B build/example -DCMAKE_PREFIX_PATH=/path/to/holoscene/prefix
# (README.md in this folder: the whole sequence, from `cmake --install` to running it).
cmake_minimum_required(VERSION 3.18)
project(holoscene_example_adas LANGUAGES CXX)
set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release)
endif()

# The components this program calls; find_package fails if the installed core lacks one.
find_package(holoscene REQUIRED COMPONENTS core stereo grid registration detect context)
# Reading the PNGs is this program's business, not the core's: OpenCV's imgcodecs.
find_package(OpenCV 4 REQUIRED COMPONENTS imgcodecs)
# holoscene::core brings its include directory, Eigen and OpenCV (its public headers use both).
add_executable(adas_chain adas_chain.cpp context_nbp.cpp)
target_link_libraries(adas_chain PRIVATE holoscene::core opencv_imgcodecs)
if(CMAKE_CXX_COMPILER_ID MATCHES "GNU|Clang")
  # No fused multiply-add, as the core: the NBP's box states then round as in Python.
  target_compile_options(adas_chain PRIVATE -Wall -Wextra -ffp-contract=off)
endif()
