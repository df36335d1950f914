vins_module(vins_datasets vins_factors vins_frontend ${OpenCV_LIBS} ZLIB::ZLIB BZip2::BZip2)
