# A downstream C++ project: finds an installed holoscene and links holoscene::core.
cmake_minimum_required(VERSION 3.18)
project(holoscene_consumer LANGUAGES CXX)
# The components it uses; find_package fails if the installed core lacks one (see holoscene_COMPONENTS).
find_package(holoscene REQUIRED COMPONENTS core stereo grid registration)
message(STATUS "holoscene components: ${holoscene_COMPONENTS} (PCL: ${HOLOSCENE_WITH_PCL})")
add_executable(consumer main.cpp)
target_link_libraries(consumer PRIVATE holoscene::core)
# The per-frame ADAS chain of docs/embedded.md.
add_executable(adas_frame adas_frame.cpp)
target_link_libraries(adas_frame PRIVATE holoscene::core)
# ctest runs both (under CMAKE_CROSSCOMPILING_EMULATOR when cross-built).
enable_testing()
add_test(NAME consumer COMMAND consumer)
add_test(NAME adas_frame COMMAND adas_frame)
