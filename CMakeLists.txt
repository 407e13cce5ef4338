cmake_minimum_required(VERSION 3.25)
project(mocapnet VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)

if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

# Clang checks the thread-safety annotations (mocapnet/thread_annotations.h)
# of every build it compiles; scripts/tsan.sh makes their warnings errors.
if(CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
  add_compile_options(-Wthread-safety)
endif()

# The fuzz build (fuzz/, scripts/fuzz.sh) is a separate clang configuration:
# libFuzzer targets with AddressSanitizer and UndefinedBehaviorSanitizer,
# -O1 -g instead of the flags below, and nothing else of the project.
option(MOCAPNET_FUZZ "Build only the libFuzzer targets of fuzz/ (clang)" OFF)
if(MOCAPNET_FUZZ)
  find_package(Eigen3 3.4 REQUIRED NO_MODULE)
  find_package(nlohmann_json 3.10 REQUIRED)
  find_package(simdjson 3 REQUIRED)
  find_package(Threads REQUIRED)
  find_package(cppzmq REQUIRED)
  find_package(PkgConfig REQUIRED)
  pkg_check_modules(HIREDIS REQUIRED IMPORTED_TARGET GLOBAL hiredis)
  include(cmake/ceres.cmake)
  set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)
  add_subdirectory(fuzz)
  return()
endif()

# Native builds use every instruction the build machine has; the portable
# build targets x86-64-v3 (AVX2 + FMA) so one binary runs on any recent x86 CPU
# (containers, other hosts).
option(MOCAPNET_PORTABLE "Build for x86-64-v3 instead of -march=native" OFF)
if(MOCAPNET_PORTABLE)
  set(MOCAPNET_ARCH_FLAGS -march=x86-64-v3)
else()
  set(MOCAPNET_ARCH_FLAGS -march=native)
endif()
set(CMAKE_CXX_FLAGS_RELEASE "-O3 -DNDEBUG")
add_compile_options(-Wall -Wextra -Wpedantic ${MOCAPNET_ARCH_FLAGS})
# A dropped Status or Result ([[nodiscard]], mocapnet/status.h) does not build.
add_compile_options(-Werror=unused-result)
# GCC 12 reports hundreds of false -Wmaybe-uninitialized warnings inside its
# own AVX-512 headers when Eigen code is vectorized (GCC PR105593).
if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU")
  add_compile_options(-Wno-maybe-uninitialized)
endif()

option(MOCAPNET_BUILD_TESTS "Build the tests" ON)
option(MOCAPNET_BUILD_BENCHMARKS "Build the Google Benchmark programs" ON)

set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)
set(CMAKE_LIBRARY_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/lib)
set(CMAKE_ARCHIVE_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/lib)

find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(nlohmann_json 3.10 REQUIRED)
# The fast path of the JSON parse (core/src/json_fast_parse.h): Debian's libsimdjson-dev.
find_package(simdjson 3 REQUIRED)
find_package(Threads REQUIRED)
# The network libraries of the server and client (cpp-httplib is a compiled
# Debian library found by pkg-config; its flags must match the build).
find_package(PkgConfig REQUIRED)
pkg_check_modules(HTTPLIB REQUIRED IMPORTED_TARGET GLOBAL cpp-httplib)
find_package(cppzmq REQUIRED)
# The shared session store's client (server/src/redis_store.h): Debian's libhiredis-dev.
pkg_check_modules(HIREDIS REQUIRED IMPORTED_TARGET GLOBAL hiredis)
# The refinement's solver (core/src/refine.cpp): Debian's libceres-dev.
include(cmake/ceres.cmake)
if(MOCAPNET_BUILD_TESTS)
  find_package(GTest REQUIRED)
  enable_testing()
  include(GoogleTest)
endif()
if(MOCAPNET_BUILD_BENCHMARKS)
  find_package(benchmark REQUIRED)
endif()

add_subdirectory(core)
add_subdirectory(proto)
add_subdirectory(server)
# The browser viewer (viewer/): bundled into build/bin/viewer, beside the
# server that serves it, on every build (esbuild takes a fraction of a
# second); without node_modules the script says so and skips it.
add_custom_target(viewer ALL COMMAND bash ${PROJECT_SOURCE_DIR}/scripts/build-viewer.sh
                  ${CMAKE_RUNTIME_OUTPUT_DIRECTORY}/viewer VERBATIM)
add_subdirectory(client)
add_subdirectory(tests)
if(MOCAPNET_BUILD_BENCHMARKS)
  add_subdirectory(bench)
endif()
