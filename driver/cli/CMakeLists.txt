# ospack_cli: the command line: one cmd_<name>.c per command (commands.h), the option parser
# (cli.h) and the helpers the commands share (shape and pour flags, JSON, plots).
# `ospack bench` lives apart, in driver/bench/ (ospack_cli_bench), so that only the program
# carries the microbenchmarks.
file(GLOB OSP_CLI_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.c)
add_library(ospack_cli STATIC ${OSP_CLI_SOURCES})
target_include_directories(ospack_cli PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(ospack_cli PUBLIC ospack_study)
