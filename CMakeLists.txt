cmake_minimum_required(VERSION 3.18)
project(vins_drt VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
add_compile_options(-Wall -Wextra)

find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(Ceres 2.1 REQUIRED)
find_package(OpenCV 4 REQUIRED COMPONENTS core imgproc imgcodecs video calib3d features2d)
find_package(yaml-cpp REQUIRED)
find_package(ZLIB REQUIRED)
# libpng and libjpeg (OpenCV decodes with them): image files are checked with them first.
find_package(PNG REQUIRED)
find_package(JPEG REQUIRED)
find_package(BZip2 REQUIRED)
find_package(SQLite3 REQUIRED)
# zstd and lz4 (ROS 2 bags' compressions): plain library and header lookups, no pkg-config.
foreach(lib zstd lz4)
  find_path(${lib}_INCLUDE_DIR ${lib}.h REQUIRED)
  find_library(${lib}_LIBRARY ${lib} REQUIRED)
  add_library(vins_${lib} INTERFACE)
  target_include_directories(vins_${lib} INTERFACE ${${lib}_INCLUDE_DIR})
  target_link_libraries(vins_${lib} INTERFACE ${${lib}_LIBRARY})
endforeach()
find_package(GTest REQUIRED)

# Real EuRoC data shipped beside the repository (see ../shared/data/README.md).
set(VINS_SHARED_DATA_DIR "${CMAKE_SOURCE_DIR}/../shared/data" CACHE PATH "Shared real test data")

# vins_module(NAME DEPS...): the folder's *.cpp as one library (public include root = repo).
function(vins_module name)
  file(GLOB sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
  if(sources)
    add_library(${name} STATIC ${sources})
    target_include_directories(${name} PUBLIC ${CMAKE_SOURCE_DIR} ${OpenCV_INCLUDE_DIRS})
    target_link_libraries(${name} PUBLIC ${ARGN})
  else()
    add_library(${name} INTERFACE)
    target_include_directories(${name} INTERFACE ${CMAKE_SOURCE_DIR} ${OpenCV_INCLUDE_DIRS})
    target_link_libraries(${name} INTERFACE ${ARGN})
  endif()
endfunction()

# Floors (a folder only links folders on a lower floor):
#   1 factors   2 frontend   3 datasets, initial   4 estimator, loop   5 config   6 app
add_subdirectory(factors)
add_subdirectory(frontend)
add_subdirectory(datasets)
add_subdirectory(initial)
add_subdirectory(estimator)
add_subdirectory(loop)
add_subdirectory(config)
add_subdirectory(app)

enable_testing()
add_subdirectory(tests)
