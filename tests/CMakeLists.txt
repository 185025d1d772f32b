find_package(Catch2 2 REQUIRED)
include(Catch)

file(GLOB HAAR_TEST_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/test_*.cpp)
haar_exclude(HAAR_TEST_SOURCES)
add_executable(haar_tests ${HAAR_TEST_SOURCES})
target_link_libraries(haar_tests PRIVATE haar Catch2::Catch2WithMain)
target_compile_options(haar_tests PRIVATE ${HAAR_WARNINGS})
# Paths go through a generated header, not -D flags, so the test binary can reuse haar's PCH.
configure_file(test_paths.h.in ${CMAKE_CURRENT_BINARY_DIR}/test_paths.h @ONLY)
target_include_directories(haar_tests PRIVATE ${CMAKE_CURRENT_BINARY_DIR})
haar_reuse_pch(haar_tests)
# One CTest entry per TEST_CASE, so `ctest -N` lists them and failures are reported individually.
# --warn NoTests: a CTest entry whose name matches no test case fails instead of passing with nothing run
# (CMake splits names at ";", so test names must not contain one).
catch_discover_tests(haar_tests WORKING_DIRECTORY ${CMAKE_SOURCE_DIR} EXTRA_ARGS --warn NoTests)
# Every haar/ folder includes only the folders below it (docs/architecture.md).
add_test(NAME layering COMMAND ${CMAKE_COMMAND} -DSOURCE_DIR=${CMAKE_SOURCE_DIR} -P ${CMAKE_CURRENT_SOURCE_DIR}/check_layers.cmake)
