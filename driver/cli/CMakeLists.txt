# ospack_cli: the command line: one cmd_<name>.c per command (commands.h), the option parser
# (cli.h) and the helpers the commands share (shape and pour flags, JSON, plots).
# `ospack bench` (cmd_bench*.c) runs the microbenchmarks of perf/: it is ospack_cli_bench, which
# the program links and no unit test does, so that only the program carries ospack_perf.
file(GLOB OSP_CLI_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.c)
file(GLOB OSP_CLI_BENCH_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/cmd_bench*.c)
list(REMOVE_ITEM OSP_CLI_SOURCES ${OSP_CLI_BENCH_SOURCES})
add_library(ospack_cli STATIC ${OSP_CLI_SOURCES})
target_include_directories(ospack_cli PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(ospack_cli PUBLIC ospack_study)
add_library(ospack_cli_bench STATIC ${OSP_CLI_BENCH_SOURCES})
target_link_libraries(ospack_cli_bench PUBLIC ospack_cli ospack_perf)
