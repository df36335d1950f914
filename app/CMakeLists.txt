# app/ is a library (so tests can call the subcommands in-process) plus the `vins` executable.
file(GLOB VINS_APP_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
list(REMOVE_ITEM VINS_APP_SOURCES ${CMAKE_CURRENT_SOURCE_DIR}/main.cpp)
add_library(vins_app ${VINS_APP_SOURCES})
target_include_directories(vins_app PUBLIC ${CMAKE_SOURCE_DIR})
target_link_libraries(vins_app PUBLIC vins_config vins_estimator vins_datasets vins_frontend vins_initial vins_factors)
add_executable(vins main.cpp)
target_link_libraries(vins PRIVATE vins_app)
set_target_properties(vins PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)
