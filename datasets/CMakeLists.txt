vins_module(vins_datasets vins_factors vins_frontend ${OpenCV_LIBS} ZLIB::ZLIB PNG::PNG JPEG::JPEG
            BZip2::BZip2 vins_zstd vins_lz4 SQLite::SQLite3)
