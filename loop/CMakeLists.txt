vins_module(vins_loop vins_frontend Ceres::ceres ${OpenCV_LIBS})
