# app/ is a library (so tests can call the subcommands in-process) plus the `vins` executable.
file(GLOB VINS_APP_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
list(REMOVE_ITEM VINS_APP_SOURCES ${CMAKE_CURRENT_SOURCE_DIR}/main.cpp)
# version_stamp.cpp: the version and the checkout's commit, rewritten on every build when they move.
set(VINS_VERSION_STAMP ${CMAKE_CURRENT_BINARY_DIR}/version_stamp.cpp)
add_custom_target(vins_version_stamp
  COMMAND ${CMAKE_COMMAND} -DSOURCE_DIR=${CMAKE_SOURCE_DIR} -DOUTPUT=${VINS_VERSION_STAMP}
          -DVERSION=${PROJECT_VERSION} -P ${CMAKE_SOURCE_DIR}/cmake/version_stamp.cmake
  BYPRODUCTS ${VINS_VERSION_STAMP}
  COMMENT "Stamping the version and source commit")
add_library(vins_app ${VINS_APP_SOURCES} ${VINS_VERSION_STAMP})
add_dependencies(vins_app vins_version_stamp)
target_include_directories(vins_app PUBLIC ${CMAKE_SOURCE_DIR})
target_link_libraries(vins_app PUBLIC vins_config vins_estimator vins_loop vins_datasets vins_frontend vins_initial vins_factors)
add_executable(vins main.cpp)
target_link_libraries(vins PRIVATE vins_app)
set_target_properties(vins PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)
