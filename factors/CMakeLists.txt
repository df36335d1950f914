vins_module(vins_factors Eigen3::Eigen Ceres::ceres)
