# Fuzz targets of the three input surfaces (see README.md here).  With -DOSP_FUZZ=ON (clang)
# each is a libFuzzer binary (tests/fuzz/run drives them); otherwise each is linked with a
# small replay main, and ctest replays the kept corpus corpus/<target>/ so that every crash
# input found stays a regression test.
# Each links the layer whose input it reads: shape files (kernels), checkpoints (the study) and
# every command line, `ospack bench`'s included (the commands with the benchmarks' library).
set(OSP_FUZZ_TARGETS fuzz_shape fuzz_checkpoint fuzz_cli)
set(OSP_FUZZ_LAYER_fuzz_shape ospack)
set(OSP_FUZZ_LAYER_fuzz_checkpoint ospack_study)
set(OSP_FUZZ_LAYER_fuzz_cli ospack_cli_bench)
foreach(t ${OSP_FUZZ_TARGETS})
  set(corpus ${CMAKE_CURRENT_SOURCE_DIR}/corpus/${t})
  if(OSP_FUZZ)
    add_executable(${t} ${t}.c)
    target_link_options(${t} PRIVATE -fsanitize=fuzzer)
    add_test(NAME ${t} COMMAND ${t} -runs=0 -close_fd_mask=3 ${corpus})
  else()
    add_executable(${t} ${t}.c replay.c)
    set_target_properties(${t} PROPERTIES OUTPUT_NAME ${t}_replay)
    add_test(NAME ${t} COMMAND ${t} ${corpus})
  endif()
  target_link_libraries(${t} PRIVATE ${OSP_FUZZ_LAYER_${t}})
  set_tests_properties(${t} PROPERTIES LABELS fuzz ENVIRONMENT "OMP_NUM_THREADS=1" SKIP_RETURN_CODE 77)
  osp_test_timeout(${t}) # tests/CMakeLists.txt
endforeach()
