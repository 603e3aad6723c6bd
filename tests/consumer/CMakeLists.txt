# A downstream C++ project: finds an installed holoscene and links holoscene::core.
cmake_minimum_required(VERSION 3.18)
project(holoscene_consumer LANGUAGES CXX)
find_package(holoscene REQUIRED)
add_executable(consumer main.cpp)
target_link_libraries(consumer PRIVATE holoscene::core)
