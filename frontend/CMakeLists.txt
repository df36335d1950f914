vins_module(vins_frontend vins_factors ${OpenCV_LIBS})
