# A program of its own that uses an installed haar (docs/cpp_library.md):
#   cmake -S examples/prompt_to_hair -B build-example -DCMAKE_PREFIX_PATH=PREFIX && cmake --build build-example
cmake_minimum_required(VERSION 3.18)
project(prompt_to_hair LANGUAGES C CXX)
set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
find_package(haar 0.1 CONFIG REQUIRED)
add_executable(prompt_to_hair prompt_to_hair.cpp)
target_link_libraries(prompt_to_hair PRIVATE haar::haar)
