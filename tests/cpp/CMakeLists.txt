find_package(GTest REQUIRED)
include(GoogleTest)

# One gtest executable per test_<module>.cpp file.
file(GLOB HOLOSCENE_CPP_TESTS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/test_*.cpp)
if(NOT HOLOSCENE_WITH_PCL)  # test_<module>*.cpp of a PCL module (cmake/pcl_sources.cmake) needs PCL
  foreach(_mod ${HOLOSCENE_PCL_MODULES})
    list(FILTER HOLOSCENE_CPP_TESTS EXCLUDE REGEX "/test_${_mod}[^/]*\\.cpp$")
  endforeach()
endif()
foreach(test_source ${HOLOSCENE_CPP_TESTS})
  get_filename_component(test_name ${test_source} NAME_WE)
  add_executable(${test_name} ${test_source})
  target_link_libraries(${test_name} PRIVATE holoscene::core GTest::gtest_main)
  # Tests may reach into internal headers (cpp/src) to check kernels against naive references.
  target_include_directories(${test_name} PRIVATE ${PROJECT_SOURCE_DIR}/cpp/src)
  target_compile_definitions(${test_name} PRIVATE HOLOSCENE_TEST_DATA="${PROJECT_SOURCE_DIR}/tests/data")
  if(HOLOSCENE_PORTABLE)
    target_compile_definitions(${test_name} PRIVATE HOLOSCENE_PORTABLE)
  endif()
  target_compile_options(${test_name} PRIVATE ${HOLOSCENE_FP_OPTIONS})
  gtest_discover_tests(${test_name} DISCOVERY_TIMEOUT 60)
endforeach()
