# ospack: shapes that pack densest when poured.  One build; see README.md.
cmake_minimum_required(VERSION 3.18)
project(ospack VERSION 0.1.0 LANGUAGES C)

option(OSP_NATIVE   "Tune for the build machine (-march=native); OFF gives a portable x86-64 build" ON)
option(OSP_OPENMP   "Threads inside a pour and over replicas/candidates (OpenMP)" ON)
option(OSP_MPI      "Spread optimizer candidates over MPI ranks (off when MPI is not found)" ON)
option(OSP_SANITIZE "Build with AddressSanitizer + UndefinedBehaviorSanitizer" OFF)
option(OSP_NTIMING  "Compile the inner timers away" OFF)
option(OSP_FUZZ     "Build the libFuzzer targets of tests/fuzz (clang only; see tests/fuzz/README.md)" OFF)

if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

set(CMAKE_C_STANDARD 17)
set(CMAKE_C_STANDARD_REQUIRED ON)
set(CMAKE_C_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)

add_compile_options(-Wall -Wextra -Wshadow -Wstrict-prototypes -Wmissing-prototypes -pedantic -fno-math-errno
                    -Wno-unknown-pragmas)
# no fused multiply-add the source does not write: the AVX-512 kernels and their portable
# loops then round alike (GCC's ISO mode already does this; clang would contract by default)
add_compile_options(-ffp-contract=off)
add_compile_definitions(_POSIX_C_SOURCE=200809L)
set(CMAKE_C_FLAGS_RELEASE "-O3 -DNDEBUG")
set(CMAKE_C_FLAGS_RELWITHDEBINFO "-O3 -g -DNDEBUG")
set(OSP_ARCH "" CACHE STRING "-march value instead of OSP_NATIVE's choice, e.g. x86-64-v3 (AVX2 + FMA)")
if(OSP_ARCH)
  add_compile_options(-march=${OSP_ARCH})
elseif(OSP_NATIVE)
  add_compile_options(-march=native)
else()
  add_compile_options(-march=x86-64 -mtune=generic)
endif()
if(OSP_NTIMING)
  add_compile_definitions(OSP_NTIMING)
endif()
if(OSP_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=undefined)
  add_link_options(-fsanitize=address,undefined)
endif()
if(OSP_FUZZ)
  if(NOT CMAKE_C_COMPILER_ID MATCHES "Clang")
    message(FATAL_ERROR "OSP_FUZZ=ON needs clang (libFuzzer), not ${CMAKE_C_COMPILER_ID}: configure a "
                        "separate build directory with -DCMAKE_C_COMPILER=clang -DOSP_FUZZ=ON (tests/fuzz/run does)")
  endif()
  # every library object carries the coverage instrumentation; the targets link libFuzzer
  add_compile_options(-fsanitize=fuzzer-no-link,address,undefined -fno-omit-frame-pointer
                      -fno-sanitize-recover=undefined -g)
  add_link_options(-fsanitize=address,undefined)
endif()

include(GNUInstallDirs)

# ---- dependencies (all from Debian: see README.md) ----
find_package(PkgConfig REQUIRED)
pkg_check_modules(FFTW3 REQUIRED IMPORTED_TARGET fftw3)
pkg_check_modules(JANSSON REQUIRED IMPORTED_TARGET jansson)
pkg_check_modules(CMOCKA REQUIRED IMPORTED_TARGET cmocka)
find_package(GSL REQUIRED)
find_library(MATH_LIB m REQUIRED)
if(OSP_OPENMP)
  find_package(OpenMP REQUIRED COMPONENTS C)
endif()
set(OSP_HAVE_MPI OFF)
if(OSP_MPI)
  find_package(MPI COMPONENTS C QUIET)
  if(MPI_C_FOUND)
    set(OSP_HAVE_MPI ON)
  else()
    message(STATUS "MPI not found: ospack optimize runs on OpenMP threads only")
  endif()
endif()

# compiler and flags, printed by every benchmark and by `ospack --version`
string(TOUPPER "${CMAKE_BUILD_TYPE}" _bt)
get_directory_property(_copts COMPILE_OPTIONS)
string(REPLACE ";" " " _copts "${_copts}")
set(OSP_BUILD_FLAGS "${CMAKE_C_FLAGS_${_bt}} ${_copts}")
set(OSP_COMPILER "${CMAKE_C_COMPILER_ID} ${CMAKE_C_COMPILER_VERSION}")
configure_file(include/ospack/config.h.in ${CMAKE_BINARY_DIR}/include/ospack/config.h @ONLY)

add_subdirectory(kernels)
add_subdirectory(driver)
add_subdirectory(perf)

# ---- install: the public headers, libospack and libospack_cmaes, ospack.pc and a CMake package
# (find_package(ospack) gives ospack::ospack, the kernels, and ospack::cmaes; tests/cli/cli_install.sh
# builds tests/external against an installed copy) ----
include(CMakePackageConfigHelpers)
install(DIRECTORY include/ospack DESTINATION ${CMAKE_INSTALL_INCLUDEDIR} FILES_MATCHING PATTERN "*.h")
install(FILES ${CMAKE_BINARY_DIR}/include/ospack/config.h DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/ospack)
install(TARGETS ospack ospack_cmaes EXPORT ospackTargets ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR})
set(OSP_CMAKE_DIR ${CMAKE_INSTALL_LIBDIR}/cmake/ospack)
install(EXPORT ospackTargets NAMESPACE ospack:: DESTINATION ${OSP_CMAKE_DIR})
configure_package_config_file(kernels/ospackConfig.cmake.in ${CMAKE_BINARY_DIR}/ospackConfig.cmake
                              INSTALL_DESTINATION ${OSP_CMAKE_DIR})
write_basic_package_version_file(${CMAKE_BINARY_DIR}/ospackConfigVersion.cmake COMPATIBILITY SameMinorVersion)
install(FILES ${CMAKE_BINARY_DIR}/ospackConfig.cmake ${CMAKE_BINARY_DIR}/ospackConfigVersion.cmake
        DESTINATION ${OSP_CMAKE_DIR})
# ospack.pc: relocatable (prefix from its own place), so `cmake --install --prefix P` works;
# the libraries are static archives, so their dependencies are in Requires.private and
# Libs.private (`pkg-config --static --libs ospack`)
set(OSP_PC_LIBDIR ${CMAKE_INSTALL_LIBDIR}/pkgconfig)
file(RELATIVE_PATH OSP_PC_TO_PREFIX /${OSP_PC_LIBDIR} /)
string(REGEX REPLACE "/$" "" OSP_PC_TO_PREFIX "${OSP_PC_TO_PREFIX}")
set(OSP_PC_OPENMP "")
if(OSP_OPENMP)
  set(OSP_PC_OPENMP "${OpenMP_C_FLAGS}")
endif()
# a sanitizer build installs instrumented libraries: a program links the sanitizers' runtime
set(OSP_PC_SANITIZE "")
if(OSP_SANITIZE OR OSP_FUZZ)
  set(OSP_PC_SANITIZE "-fsanitize=address,undefined")
  target_link_options(ospack INTERFACE $<INSTALL_INTERFACE:-fsanitize=address,undefined>)
endif()
string(JOIN " " OSP_PC_LIBS_PRIVATE ${OSP_PC_SANITIZE} ${OSP_PC_OPENMP} -lm)
configure_file(kernels/ospack.pc.in ${CMAKE_BINARY_DIR}/ospack.pc @ONLY)
install(FILES ${CMAKE_BINARY_DIR}/ospack.pc DESTINATION ${OSP_PC_LIBDIR})

enable_testing()
add_subdirectory(tests)
