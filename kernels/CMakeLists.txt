# libospack: the numerical library.  Every kernels/*/*.c is part of it (base: allocation,
# errors, files, timers; shape: shapes, their union, shape files, STL, LAMMPS molecules; engine:
# the system and the step; pour: insertion, the pour, phi, packings' files; analysis: g(r), S(q),
# the wall fit).  Installed with the CMA-ES
# library (CMakeLists.txt at the top; the package files ospack.pc.in, ospackConfig.cmake.in here).
file(GLOB OSP_KERNEL_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*/*.c)
add_library(ospack STATIC ${OSP_KERNEL_SOURCES})
target_include_directories(ospack PUBLIC $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}/include>
                                         $<BUILD_INTERFACE:${PROJECT_BINARY_DIR}/include>
                                         $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
# libm by its full path in the build, as -lm once installed
target_link_libraries(ospack PUBLIC PkgConfig::JANSSON PkgConfig::FFTW3 GSL::gsl
                                    $<BUILD_INTERFACE:${MATH_LIB}> $<INSTALL_INTERFACE:m>)
if(OSP_OPENMP)
  target_link_libraries(ospack PUBLIC OpenMP::OpenMP_C)
endif()
