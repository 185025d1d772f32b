find_package(Catch2 2 REQUIRED)
include(Catch)

file(GLOB HAAR_TEST_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/test_*.cpp)
haar_exclude(HAAR_TEST_SOURCES)
add_executable(haar_tests ${HAAR_TEST_SOURCES})
target_link_libraries(haar_tests PRIVATE haar_internal Catch2::Catch2WithMain)
target_compile_options(haar_tests PRIVATE ${HAAR_WARNINGS})
# Paths go through a generated header, not -D flags, so the test binary can reuse haar's PCH.
configure_file(test_paths.h.in ${CMAKE_CURRENT_BINARY_DIR}/test_paths.h @ONLY)
target_include_directories(haar_tests PRIVATE ${CMAKE_CURRENT_BINARY_DIR})
haar_reuse_pch(haar_tests)
# One CTest entry per TEST_CASE, so `ctest -N` lists them and failures are reported individually.
# --warn NoTests: a CTest entry whose name matches no test case fails instead of passing with nothing run
# (CMake splits names at ";", so test names must not contain one).
catch_discover_tests(haar_tests TEST_SPEC "~[cuda]" WORKING_DIRECTORY ${CMAKE_SOURCE_DIR} EXTRA_ARGS --warn NoTests)
# Tests that need a GPU: label `cuda` (ctest -L cuda), reported as skipped where none is visible.
catch_discover_tests(haar_tests TEST_SPEC "[cuda]" WORKING_DIRECTORY ${CMAKE_SOURCE_DIR} EXTRA_ARGS --warn NoTests
                     PROPERTIES LABELS cuda SKIP_REGULAR_EXPRESSION "skipped: no CUDA device visible")
# Every haar/ folder includes only the folders below it (docs/architecture.md).
add_test(NAME layering COMMAND ${CMAKE_COMMAND} -DSOURCE_DIR=${CMAKE_SOURCE_DIR} -P ${CMAKE_CURRENT_SOURCE_DIR}/check_layers.cmake)
# --device cuda without a GPU: one line naming the fix, exit 2, nothing written (skipped where one is visible).
add_test(NAME device_cuda_without_gpu COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/check_device_error.sh ${CMAKE_BINARY_DIR}
         ${CMAKE_BINARY_DIR}/test_scratch/device_error WORKING_DIRECTORY ${CMAKE_SOURCE_DIR})
set_tests_properties(device_cuda_without_gpu PROPERTIES SKIP_RETURN_CODE 77)
if(HAAR_BUILD_BENCH)
  # scripts/gpu_run.sh end to end on the CPU at tiny sizes, with this build's tools (issue 34).
  add_test(NAME gpu_run_dry_run COMMAND ${CMAKE_SOURCE_DIR}/scripts/gpu_run.sh --dry-run --bin ${CMAKE_BINARY_DIR}
           --out ${CMAKE_BINARY_DIR}/test_scratch/gpu_run WORKING_DIRECTORY ${CMAKE_SOURCE_DIR})
  set_tests_properties(gpu_run_dry_run PROPERTIES TIMEOUT 900)
endif()
# SIGKILL at any moment, three times, then --resume: bit-identical to the uninterrupted run (issue 39).
foreach(tool train_vae train_diffusion)
  add_test(NAME ${tool}_survives_sigkill COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/check_kill_resume.sh ${CMAKE_BINARY_DIR}
           ${CMAKE_BINARY_DIR}/test_scratch/kill_${tool} ${tool} WORKING_DIRECTORY ${CMAKE_SOURCE_DIR})
  set_tests_properties(${tool}_survives_sigkill PROPERTIES TIMEOUT 600)
endforeach()
# Data-parallel training (issue 36): 2 Gloo ranks against one process, resume 2 → 1, a rank killed or
# stopped, haar_launch and (where installed) torchrun. compare_weights is its tolerance check.
add_executable(compare_weights ${CMAKE_CURRENT_SOURCE_DIR}/compare_weights.cpp)
target_link_libraries(compare_weights PRIVATE haar_internal)
target_compile_options(compare_weights PRIVATE ${HAAR_WARNINGS})
haar_reuse_pch(compare_weights)
foreach(tool train_vae train_diffusion)
  add_test(NAME ${tool}_data_parallel COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/check_data_parallel.sh ${CMAKE_BINARY_DIR}
           ${CMAKE_BINARY_DIR}/test_scratch/data_parallel_${tool} ${tool} WORKING_DIRECTORY ${CMAKE_SOURCE_DIR})
  set_tests_properties(${tool}_data_parallel PROPERTIES TIMEOUT 600)
endforeach()
# The published HAAR weights' path (issue 38): import-checkpoint of the reference layout, then haar_sample.
add_test(NAME import_checkpoint_sample COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/check_import_checkpoint.sh ${CMAKE_BINARY_DIR}
         ${CMAKE_BINARY_DIR}/test_scratch/import_checkpoint WORKING_DIRECTORY ${CMAKE_SOURCE_DIR})
set_tests_properties(import_checkpoint_sample PROPERTIES TIMEOUT 300)
