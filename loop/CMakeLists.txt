vins_module(vins_loop vins_frontend vins_datasets Ceres::ceres ${OpenCV_LIBS})
