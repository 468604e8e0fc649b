# The `ospack` program, in three layers, each its own library in its own folder; every
# dependency points down (a layer never includes or links one above it):
#   ospack (kernels/)  <-  ospack_cmaes (cmaes/)  <-  ospack_study (study/)  <-  ospack_cli (cli/)
# and main.c, the command table, makes the program of them with `ospack bench`, the one
# command that links the microbenchmarks of perf/ (ospack_cli_bench, bench/).
add_subdirectory(cmaes)
add_subdirectory(study)
add_subdirectory(cli)
add_subdirectory(bench)
add_executable(ospack_exe main.c)
set_target_properties(ospack_exe PROPERTIES OUTPUT_NAME ospack RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR})
target_link_libraries(ospack_exe PRIVATE ospack_cli_bench)
