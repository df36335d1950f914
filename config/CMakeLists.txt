vins_module(vins_config vins_estimator vins_loop vins_datasets vins_initial vins_frontend vins_factors yaml-cpp)
target_compile_definitions(vins_config PUBLIC VINS_CONFIG_DIR="${CMAKE_SOURCE_DIR}/config")
