# ospack_cmaes: CMA-ES with an ask-and-tell interface, its checkpoint records and uncertainty
# handling (public headers include/ospack/cmaes.h, recio.h), and the benchmark functions of
# the optimizer's tests and `ospack bench cmaes` (testfns.h, private).  Every cmaes/*.c.
file(GLOB OSP_CMAES_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.c)
add_library(ospack_cmaes STATIC ${OSP_CMAES_SOURCES})
target_include_directories(ospack_cmaes PUBLIC $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}>)
# installed beside libospack as ospack::cmaes (kernels/ospackConfig.cmake.in, ospack.pc.in)
set_target_properties(ospack_cmaes PROPERTIES EXPORT_NAME cmaes)
target_link_libraries(ospack_cmaes PUBLIC ospack)
