# ctest: one executable per module (tests/LAYER/test_*.c, cmocka: engine, shape, pour, analysis,
# optimizer) and end-to-end scripts (tests/cli/cli_*.sh).
# A test whose file name contains "_long" gets LABELS long.

# TIMEOUT of every test, so that a hang fails (CI included) instead of stalling: about 5x the
# test's time in the slowest build .ci/run makes (native with ASan + UBSan; cli_valgrind in the
# portable build) on a 2-vCPU machine shared with other work, measured seconds beside each, and
# at least 60 s; a test not listed here took at most 8 s and gets 60 s.
set(OSP_TEST_TIMEOUTS
    test_pour 800           # 150 s
    cli_optimize_resume 1000 # 190 s
    cli_optimize 300        # 59 s
    cli_optimize_mpi 300    # 56 s
    cli_disk 240            # 41 s
    cli_valgrind 450        # 80 s
    cli_gofr 90             # 16 s
    cli_pour 90             # 13 s
    cli_bench 90            # 11 s
    cli_bench_cmaes_long 150 # 26 s
    test_protocol 300       # 10 s in the native build on the shared machine
    test_timestep 120       # 3 s in the native build
)
function(osp_test_timeout name)
  list(FIND OSP_TEST_TIMEOUTS ${name} i)
  set(seconds 60)
  if(i GREATER -1)
    math(EXPR i "${i} + 1")
    list(GET OSP_TEST_TIMEOUTS ${i} seconds)
  endif()
  set_tests_properties(${name} PROPERTIES TIMEOUT ${seconds})
endfunction()

# Each unit test links the lowest layer it tests (driver/CMakeLists.txt): the kernels unless
# listed here.  None links the command line or the microbenchmarks (ospack_perf).
set(OSP_TEST_LAYERS
    test_cmaes ospack_cmaes
    test_recio ospack_cmaes
    test_optimize ospack_study
)
file(GLOB OSP_UNIT_TESTS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*/test_*.c)
foreach(src ${OSP_UNIT_TESTS})
  get_filename_component(name ${src} NAME_WE)
  add_executable(${name} ${src})
  list(FIND OSP_TEST_LAYERS ${name} i)
  set(layer ospack)
  if(i GREATER -1)
    math(EXPR i "${i} + 1")
    list(GET OSP_TEST_LAYERS ${i} layer)
  endif()
  target_link_libraries(${name} PRIVATE ${layer} PkgConfig::CMOCKA)
  target_include_directories(${name} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
  # the tests' own folder (data/, fuzz/corpus/), whichever layer's folder the test is in
  target_compile_definitions(${name} PRIVATE OSP_TESTS_DIR="${CMAKE_CURRENT_SOURCE_DIR}")
  add_test(NAME ${name} COMMAND ${name})
  # exit 77: a test that cannot check something in this build (testutil.h, osp_skip)
  set_tests_properties(${name} PROPERTIES ENVIRONMENT "OMP_NUM_THREADS=2" SKIP_RETURN_CODE 77)
  osp_test_timeout(${name})
  if(name MATCHES "_long")
    set_tests_properties(${name} PROPERTIES LABELS long)
  endif()
endforeach()

file(GLOB OSP_CLI_TESTS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/cli/cli_*.sh)
foreach(src ${OSP_CLI_TESTS})
  get_filename_component(name ${src} NAME_WE)
  add_test(NAME ${name} COMMAND bash ${src} $<TARGET_FILE:ospack_exe> ${CMAKE_CURRENT_SOURCE_DIR})
  # exit 77: the script cannot test here (e.g. cli_disk.sh without mount rights) and says why
  set_tests_properties(${name} PROPERTIES SKIP_RETURN_CODE 77)
  osp_test_timeout(${name})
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
