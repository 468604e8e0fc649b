# ctest: one executable per module (tests/test_*.c, cmocka) and end-to-end scripts (tests/cli_*.sh).
# A test whose file name contains "_long" gets LABELS long.
file(GLOB OSP_UNIT_TESTS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/test_*.c)
foreach(src ${OSP_UNIT_TESTS})
  get_filename_component(name ${src} NAME_WE)
  add_executable(${name} ${src})
  target_link_libraries(${name} PRIVATE ospack_driver PkgConfig::CMOCKA)
  target_include_directories(${name} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
  add_test(NAME ${name} COMMAND ${name})
  # exit 77: a test that cannot check something in this build (testutil.h, osp_skip)
  set_tests_properties(${name} PROPERTIES ENVIRONMENT "OMP_NUM_THREADS=2" SKIP_RETURN_CODE 77)
  if(name MATCHES "_long")
    set_tests_properties(${name} PROPERTIES LABELS long)
  endif()
endforeach()

file(GLOB OSP_CLI_TESTS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/cli_*.sh)
foreach(src ${OSP_CLI_TESTS})
  get_filename_component(name ${src} NAME_WE)
  add_test(NAME ${name} COMMAND bash ${src} $<TARGET_FILE:ospack_exe> ${CMAKE_CURRENT_SOURCE_DIR})
  # exit 77: the script cannot test here (e.g. cli_disk.sh without mount rights) and says why
  set_tests_properties(${name} PROPERTIES SKIP_RETURN_CODE 77)
  if(name MATCHES "_long")
    set_tests_properties(${name} PROPERTIES LABELS long)
  endif()
endforeach()

# fuzz targets: libFuzzer binaries with -DOSP_FUZZ=ON, corpus replays (ctest) otherwise
add_subdirectory(fuzz)

# Open MPI's own start-up allocations are never freed (and come from plugins unloaded before
# exit, so no suppression can name them): under the sanitizers the MPI test skips leak
# detection; the same code paths are leak-checked by every other test.
if(OSP_SANITIZE)
  set_tests_properties(cli_optimize_mpi PROPERTIES ENVIRONMENT "ASAN_OPTIONS=detect_leaks=0")
endif()

# valgrind cannot decode AVX-512: memcheck runs only in a portable build (-DOSP_NATIVE=OFF;
# .ci/run makes one) and the script skips itself in a native one.
set_tests_properties(cli_valgrind PROPERTIES ENVIRONMENT "OSP_BUILD_NATIVE=${OSP_NATIVE}")
