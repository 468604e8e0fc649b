# A program outside the ospack build, against an installed copy: tests/cli/cli_install.sh
# configures it with CMAKE_PREFIX_PATH set to the install prefix.
cmake_minimum_required(VERSION 3.18)
project(ospack_external LANGUAGES C)
find_package(ospack 0.1 REQUIRED)
add_executable(uses_ospack uses_ospack.c)
set_target_properties(uses_ospack PROPERTIES C_STANDARD 17 C_STANDARD_REQUIRED ON)
target_link_libraries(uses_ospack PRIVATE ospack::cmaes ospack::ospack)
