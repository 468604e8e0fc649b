# ospack_cli_bench: the `ospack bench` command (cmd_bench*.c), over the microbenchmarks of perf/
# (ospack_perf).  Only the program links it, so no unit test carries the benchmarks.
file(GLOB OSP_CLI_BENCH_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.c)
add_library(ospack_cli_bench STATIC ${OSP_CLI_BENCH_SOURCES})
target_link_libraries(ospack_cli_bench PUBLIC ospack_cli ospack_perf)
