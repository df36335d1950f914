vins_module(vins_frontend vins_factors ${OpenCV_LIBS})
# Lets the detector's loops vectorize: square roots of non-negative sums, max reductions and
# comparisons of finite values (the eigenvalues come from 8-bit images, never NaN or Inf).
if(CMAKE_CXX_COMPILER_ID MATCHES "GNU|Clang")
  set_source_files_properties(corner_detector.cpp PROPERTIES COMPILE_OPTIONS "-fno-math-errno;-ffinite-math-only;-fno-signed-zeros")
endif()
# The LK and affine-refinement kernels pass 8-float vectors between always-inlined helpers only, so the warning that
# such vectors change the ABI without AVX concerns no real call.
if(CMAKE_CXX_COMPILER_ID MATCHES "GNU|Clang")
  set_source_files_properties(pyramidal_lk.cpp affine_refiner.cpp PROPERTIES COMPILE_OPTIONS "-Wno-psabi")
endif()
