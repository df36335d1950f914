# One test executable per module folder: tests/<module>/*_test.cpp -> test_<module>.
include(GoogleTest)
set(VINS_TEST_MODULES factors frontend datasets initial estimator loop config app)
foreach(module ${VINS_TEST_MODULES})
  file(GLOB_RECURSE sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/${module}/*_test.cpp)
  if(sources)
    add_executable(test_${module} ${sources})
    target_link_libraries(test_${module} PRIVATE vins_${module} GTest::gmock GTest::gtest GTest::gtest_main)
    target_include_directories(test_${module} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
    target_compile_definitions(test_${module} PRIVATE
      VINS_SHARED_DATA_DIR="${VINS_SHARED_DATA_DIR}"
      VINS_SOURCE_DIR="${CMAKE_SOURCE_DIR}"
      VINS_BINARY="$<TARGET_FILE:vins>")
    if(module STREQUAL "frontend")
      target_link_libraries(test_frontend PRIVATE opencv_ccalib)  # cv::omnidir, a reference
    endif()
    if(module STREQUAL "app")
      add_dependencies(test_${module} vins)
    endif()
    gtest_discover_tests(test_${module} DISCOVERY_TIMEOUT 120 PROPERTIES TIMEOUT 600)
  endif()
endforeach()
