# ospack_study: the shape optimization (optimize.h): CMA-ES over the shape parameters, one pour
# per candidate, over OpenMP threads and MPI ranks, every generation checkpointed.
add_library(ospack_study STATIC optimize.c)
target_include_directories(ospack_study PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(ospack_study PUBLIC ospack_cmaes)
if(OSP_HAVE_MPI)
  target_link_libraries(ospack_study PUBLIC MPI::MPI_C)
  target_compile_definitions(ospack_study PUBLIC OSP_USE_MPI=1)
endif()
