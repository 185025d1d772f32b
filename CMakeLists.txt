cmake_minimum_required(VERSION 3.18)
project(haar VERSION 0.1.0 LANGUAGES C CXX)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

option(HAAR_BUILD_TESTS "Build the Catch2 test suite" ON)
option(HAAR_BUILD_BENCH "Build the benchmarks in bench/" ON)
option(HAAR_USE_PCH "Precompile <torch/torch.h> for the translation units that use it" ON)

# ccache speeds up rebuilds on 2-core machines; the sloppiness settings let it cache PCH users.
find_program(HAAR_CCACHE ccache)
if(HAAR_CCACHE AND NOT CMAKE_CXX_COMPILER_LAUNCHER)
  set(CMAKE_CXX_COMPILER_LAUNCHER ${CMAKE_COMMAND} -E env
      CCACHE_SLOPPINESS=pch_defines,time_macros,include_file_mtime,include_file_ctime ${HAAR_CCACHE})
endif()

# LibTorch: Debian's 1.13 (CPU) by default, or PyTorch's 2.x wheel (scripts/install_deps.sh --torch pip,
# scripts/build.sh --torch pip [--cuda]). A CUDA-enabled LibTorch also needs the CUDA toolkit found.
option(HAAR_WITH_CUDA "Link LibTorch's CUDA libraries (needs a CUDA-enabled LibTorch)" OFF)
find_package(Torch REQUIRED)
# PyTorch's wheel finds the nvidia-* wheels' libraries (cuSPARSELt, NVSHMEM, cuFile, …) through its own run
# path, $ORIGIN/../../nvidia/*/lib; the linker needs them named to follow libtorch_cuda's dependencies.
file(GLOB HAAR_NVIDIA_LIBDIRS "${TORCH_INSTALL_PREFIX}/../nvidia/*/lib")
foreach(dir ${HAAR_NVIDIA_LIBDIRS})
  add_link_options("LINKER:-rpath-link,${dir}")
endforeach()
if(HAAR_WITH_CUDA)
  if(NOT TARGET torch_cuda)
    message(FATAL_ERROR "HAAR_WITH_CUDA=ON but the LibTorch in '${Torch_DIR}' was built without CUDA; "
                        "use scripts/install_deps.sh --torch pip and scripts/build.sh --torch pip --cuda")
  endif()
  set(HAAR_TORCH_LIBRARIES ${TORCH_LIBRARIES})
elseif(TARGET torch_cuda)
  # A CUDA-enabled LibTorch built for CPU only: its CPU half, so the tools never load libtorch_cuda.
  set(HAAR_TORCH_LIBRARIES torch_cpu c10)
  separate_arguments(HAAR_TORCH_CXX_FLAGS UNIX_COMMAND "${TORCH_CXX_FLAGS}")  # the torch target's flags
else()
  set(HAAR_TORCH_LIBRARIES ${TORCH_LIBRARIES})
endif()
if(TARGET torch_cuda AND CUDAToolkit_LIBRARY_DIR)
  # Even libtorch_cpu of a CUDA-enabled LibTorch needs the toolkit's cudart and CUPTI. An old-style RPATH
  # (not RUNPATH) also serves the libraries' own dependencies, so no LD_LIBRARY_PATH is needed.
  list(APPEND CMAKE_BUILD_RPATH ${CUDAToolkit_LIBRARY_DIR})
  add_link_options("LINKER:--disable-new-dtags")
endif()
message(STATUS "haar: LibTorch ${Torch_VERSION} from ${Torch_DIR}, CUDA ${HAAR_WITH_CUDA}")
find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(yaml-cpp REQUIRED)
find_package(spdlog REQUIRED)
find_package(HDF5 REQUIRED COMPONENTS C)
find_package(CLI11 REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
find_package(PNG REQUIRED)
find_package(Threads REQUIRED)
find_path(NANOFLANN_INCLUDE_DIR nanoflann.hpp REQUIRED)

# yaml-cpp 0.7 (Debian 12) exports the plain target name; 0.8 adds the namespaced alias.
if(TARGET yaml-cpp::yaml-cpp)
  set(HAAR_YAML_TARGET yaml-cpp::yaml-cpp)
else()
  set(HAAR_YAML_TARGET yaml-cpp)
endif()

set(HAAR_WARNINGS -Wall -Wextra)

# Coverage-guided fuzzing of every reader (fuzz/, scripts/fuzz.sh, docs/robustness.md): clang's libFuzzer,
# with AddressSanitizer and UndefinedBehaviorSanitizer over the whole library. A build of its own: the
# tools, tests and benchmarks are left out of it.
option(HAAR_FUZZ "Build the libFuzzer targets in fuzz/ (needs clang)" OFF)
if(HAAR_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
    message(FATAL_ERROR "HAAR_FUZZ=ON needs clang (CC=clang CXX=clang++); scripts/fuzz.sh --build configures it")
  endif()
  set(HAAR_SANITIZERS -fsanitize=address,undefined -fno-sanitize-recover=undefined -fno-omit-frame-pointer)
  add_compile_options(-fsanitize=fuzzer-no-link ${HAAR_SANITIZERS})
  add_compile_definitions(HAAR_FUZZING)  # core/child_probe.h: crashes stay in the fuzzer's sight
  add_link_options(${HAAR_SANITIZERS})
  set(HAAR_BUILD_TESTS OFF)
  set(HAAR_BUILD_BENCH OFF)
endif()

# Sources split by whether they need LibTorch: only the torch group pays for the (large) PCH.
file(GLOB HAAR_ALL_SOURCES CONFIGURE_DEPENDS ${CMAKE_SOURCE_DIR}/haar/*/*.cpp)
# Developers' escape hatch: leave out sources (library, apps, benches, tests) whose path matches, e.g.
# -DHAAR_EXCLUDE_REGEX='synth' while that work is in progress in the same tree. Empty for real builds.
set(HAAR_EXCLUDE_REGEX "" CACHE STRING "Regex of source paths to leave out of the build (development only)")
macro(haar_exclude list_var)
  if(HAAR_EXCLUDE_REGEX)
    list(FILTER ${list_var} EXCLUDE REGEX "${HAAR_EXCLUDE_REGEX}")
  endif()
endmacro()
haar_exclude(HAAR_ALL_SOURCES)
set(HAAR_TORCH_SOURCES)
set(HAAR_PLAIN_SOURCES)
foreach(src ${HAAR_ALL_SOURCES})
  file(STRINGS ${src} uses_torch REGEX "#include <(torch|ATen|c10)/")
  if(uses_torch)
    list(APPEND HAAR_TORCH_SOURCES ${src})
  else()
    list(APPEND HAAR_PLAIN_SOURCES ${src})
  endif()
endforeach()

# The library's objects, compiled once: position-independent and with hidden visibility, so the same
# objects make the static library, the shared one (-DBUILD_SHARED_LIBS=ON, which exports only the public
# API of haar/haar.h: HAAR_API in haar/core/export.h) and the tools. The tools are compiled the same way
# (-fPIC, hidden), so they can reuse the library's PCH (haar_reuse_pch).
set(CMAKE_CXX_VISIBILITY_PRESET hidden)
# Installed tools and a shared libhaar keep the run path to the libraries they were linked with (PyTorch's
# wheel lies outside the system's library folders).
set(CMAKE_INSTALL_RPATH_USE_LINK_PATH ON)
if(NOT TORCH_INSTALL_PREFIX MATCHES "^/usr(/lib)?$")
  # The link path leaves out folders inside the project, where scripts/install_deps.sh puts the wheel.
  list(APPEND CMAKE_INSTALL_RPATH "${TORCH_INSTALL_PREFIX}/lib" ${HAAR_NVIDIA_LIBDIRS})
endif()
set(CMAKE_VISIBILITY_INLINES_HIDDEN ON)
include(GNUInstallDirs)
add_library(haar_objects OBJECT ${HAAR_PLAIN_SOURCES} ${HAAR_TORCH_SOURCES})
set_target_properties(haar_objects PROPERTIES POSITION_INDEPENDENT_CODE ON)
target_compile_options(haar_objects PRIVATE ${HAAR_WARNINGS})
set_property(SOURCE ${CMAKE_SOURCE_DIR}/haar/api/library_info.cpp APPEND PROPERTY COMPILE_DEFINITIONS HAAR_VERSION="${PROJECT_VERSION}")
# Where scripts/install_deps.sh puts the pretrained text encoders (paths.cpp; HAAR_DEPS_DIR there).
set(HAAR_DEPS_DIR "${CMAKE_SOURCE_DIR}/.deps" CACHE PATH "scripts/install_deps.sh's folder (its HAAR_DEPS_DIR)")
set_property(SOURCE ${CMAKE_SOURCE_DIR}/haar/core/paths.cpp APPEND PROPERTY COMPILE_DEFINITIONS HAAR_SOURCE_DEPS_DIR="${HAAR_DEPS_DIR}")
# What every user of the objects needs. The header-only dependencies stay out of the installed package
# (no public header includes them); the compiled ones go with a static library.
set(HAAR_LINK_DEPENDENCIES -Wl,--push-state,--no-as-needed stdc++ -Wl,--pop-state ${HAAR_TORCH_LIBRARIES} ${HAAR_YAML_TARGET}
    spdlog::spdlog HDF5::HDF5 PNG::PNG Threads::Threads)
set(HAAR_HEADER_DEPENDENCIES Eigen3::Eigen CLI11::CLI11 nlohmann_json::nlohmann_json)
function(haar_usage target scope)
  target_include_directories(${target} ${scope} $<BUILD_INTERFACE:${CMAKE_SOURCE_DIR}> $<BUILD_INTERFACE:${NANOFLANN_INCLUDE_DIR}>
                             $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
  target_compile_definitions(${target} ${scope} $<BUILD_INTERFACE:HAAR_SOURCE_DATA_DIR="${CMAKE_SOURCE_DIR}/data">
                             $<BUILD_INTERFACE:HAAR_SOURCE_CONFIG_DIR="${CMAKE_SOURCE_DIR}/configs">)
  target_include_directories(${target} SYSTEM ${scope} "$<BUILD_INTERFACE:${TORCH_INCLUDE_DIRS}>")
  if(HAAR_WITH_CUDA)
    # c10d's NCCL backend for --device cuda (process_group.cpp). Public: the tools reuse the library's PCH,
    # which is valid only with the same definitions.
    target_compile_definitions(${target} ${scope} HAAR_WITH_NCCL)
  endif()
  target_compile_options(${target} ${scope} "$<BUILD_INTERFACE:${HAAR_TORCH_CXX_FLAGS}>")
  # libstdc++ first among the tools' needed libraries: PyTorch's wheel exports copies of std::filesystem
  # (libtorch.so, libtorch_cpu.so, built with a toolset that links part of libstdc++ statically), and a
  # tool's remove_all bound to libtorch.so's crashes (seen on 2.11). Listed first, the system's copy wins.
  target_link_libraries(${target} ${scope} ${HAAR_LINK_DEPENDENCIES})
  foreach(dep ${HAAR_HEADER_DEPENDENCIES})
    target_link_libraries(${target} ${scope} $<BUILD_INTERFACE:${dep}>)
  endforeach()
endfunction()
haar_usage(haar_objects PUBLIC)
if(HAAR_USE_PCH AND HAAR_TORCH_SOURCES)
  # Per-source PCH: plain geometry/io files stay fast, torch files skip re-parsing torch.h (~10 s each).
  target_precompile_headers(haar_objects PRIVATE "$<$<COMPILE_LANGUAGE:CXX>:${CMAKE_SOURCE_DIR}/haar/core/torch_pch.h>")
  set_source_files_properties(${HAAR_PLAIN_SOURCES} PROPERTIES SKIP_PRECOMPILE_HEADERS ON)
endif()

# libhaar: static by default, shared with -DBUILD_SHARED_LIBS=ON. A shared libhaar exports the public API
# only, so the tools, tests and benchmarks (which use the internal layers) link a static copy of the
# same objects.
add_library(haar $<TARGET_OBJECTS:haar_objects>)
add_library(haar::haar ALIAS haar)
set_target_properties(haar PROPERTIES VERSION ${PROJECT_VERSION} SOVERSION ${PROJECT_VERSION_MAJOR}.${PROJECT_VERSION_MINOR})
if(BUILD_SHARED_LIBS)
  haar_usage(haar PRIVATE)
  target_include_directories(haar INTERFACE $<BUILD_INTERFACE:${CMAKE_SOURCE_DIR}> $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
  add_library(haar_internal STATIC $<TARGET_OBJECTS:haar_objects>)
  haar_usage(haar_internal PUBLIC)
else()
  haar_usage(haar PUBLIC)
  add_library(haar_internal ALIAS haar)
endif()

# Executables share haar's PCH (same flags by construction: no per-target definitions or options).
function(haar_reuse_pch target)
  if(HAAR_USE_PCH AND HAAR_TORCH_SOURCES)
    target_precompile_headers(${target} REUSE_FROM haar_objects)
    target_compile_options(${target} PRIVATE -fPIC)  # the PCH's code model (-fPIE would invalidate it)
  endif()
endfunction()

file(GLOB HAAR_APP_SOURCES CONFIGURE_DEPENDS ${CMAKE_SOURCE_DIR}/apps/*.cpp)
haar_exclude(HAAR_APP_SOURCES)
if(HAAR_FUZZ)
  set(HAAR_APP_SOURCES)
endif()
foreach(app_src ${HAAR_APP_SOURCES})
  get_filename_component(app ${app_src} NAME_WE)
  add_executable(${app} ${app_src})
  target_link_libraries(${app} PRIVATE haar_internal)
  target_compile_options(${app} PRIVATE ${HAAR_WARNINGS})
  haar_reuse_pch(${app})
endforeach()

if(HAAR_BUILD_BENCH)
  file(GLOB HAAR_BENCH_SOURCES CONFIGURE_DEPENDS ${CMAKE_SOURCE_DIR}/bench/*.cpp)
  haar_exclude(HAAR_BENCH_SOURCES)
  foreach(b ${HAAR_BENCH_SOURCES})
    get_filename_component(name ${b} NAME_WE)
    add_executable(${name} ${b})
    target_link_libraries(${name} PRIVATE haar_internal)
    target_compile_options(${name} PRIVATE ${HAAR_WARNINGS})
    haar_reuse_pch(${name})
  endforeach()
endif()

if(HAAR_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()

if(HAAR_FUZZ)
  # One target per reader; the hair formats share one source, told its extension.
  set(HAAR_FUZZ_TARGETS)
  foreach(ext data hair ply obj bin)
    add_executable(fuzz_${ext} fuzz/fuzz_hair.cpp)
    target_compile_definitions(fuzz_${ext} PRIVATE HAAR_FUZZ_EXT="${ext}")
    list(APPEND HAAR_FUZZ_TARGETS fuzz_${ext})
  endforeach()
  foreach(name safetensors pth yaml hdf5 tokenizer)
    add_executable(fuzz_${name} fuzz/fuzz_${name}.cpp)
    list(APPEND HAAR_FUZZ_TARGETS fuzz_${name})
  endforeach()
  foreach(t ${HAAR_FUZZ_TARGETS})
    target_link_libraries(${t} PRIVATE haar_internal)
    target_compile_options(${t} PRIVATE ${HAAR_WARNINGS})
    target_link_options(${t} PRIVATE -fsanitize=fuzzer)
  endforeach()
endif()

# Installation (docs/cpp_library.md): libhaar with its public headers and CMake package, the tools, and
# the shipped data and configs under share/haar, where the installed tools find them (haar/core/paths.h).
set(HAAR_PUBLIC_HEADERS haar/haar.h haar/api/generator.h haar/api/hairstyle.h haar/api/library_info.h haar/core/error.h
    haar/core/export.h)
foreach(header ${HAAR_PUBLIC_HEADERS})
  get_filename_component(dir ${header} DIRECTORY)
  install(FILES ${header} DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/${dir})
endforeach()
install(TARGETS haar EXPORT haarTargets ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR} LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR}
        RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
foreach(app_src ${HAAR_APP_SOURCES})
  get_filename_component(app ${app_src} NAME_WE)
  install(TARGETS ${app} RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
endforeach()
install(DIRECTORY data/models/default DESTINATION share/haar/data/models)
install(DIRECTORY data/head data/prompts DESTINATION share/haar/data)
install(DIRECTORY configs/ DESTINATION share/haar/configs)
install(DIRECTORY ${HAAR_DEPS_DIR}/text-encoders/ DESTINATION share/haar/text-encoders OPTIONAL)
install(EXPORT haarTargets NAMESPACE haar:: DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/haar)
include(CMakePackageConfigHelpers)
if(NOT BUILD_SHARED_LIBS)
  set(BUILD_SHARED_LIBS OFF)  # spelled out in haarConfig.cmake
endif()
configure_package_config_file(cmake/haarConfig.cmake.in ${CMAKE_BINARY_DIR}/haarConfig.cmake
                              INSTALL_DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/haar)
write_basic_package_version_file(${CMAKE_BINARY_DIR}/haarConfigVersion.cmake COMPATIBILITY SameMinorVersion)
install(FILES ${CMAKE_BINARY_DIR}/haarConfig.cmake ${CMAKE_BINARY_DIR}/haarConfigVersion.cmake
        DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/haar)
