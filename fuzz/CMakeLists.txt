# libFuzzer targets, one per parser of outside bytes (configured by the
# top-level CMakeLists.txt only with -DMOCAPNET_FUZZ=ON; run by scripts/fuzz.sh).
#
# The project sources a target needs are compiled here again with the
# sanitizers and libFuzzer's coverage instrumentation, so a finding inside
# core/ or server/ code is reported where it happens.
if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
  message(FATAL_ERROR "MOCAPNET_FUZZ needs clang (CMAKE_CXX_COMPILER=clang++-14)")
endif()

set(MOCAPNET_SANITIZERS -fsanitize=address,undefined -fno-sanitize-recover=undefined)
set(MOCAPNET_FUZZ_COMPILE -O1 -g -fno-omit-frame-pointer ${MOCAPNET_SANITIZERS})

set(core ${PROJECT_SOURCE_DIR}/core/src)
include(${PROJECT_SOURCE_DIR}/core/sources.cmake)
add_library(mocapnet_fuzz_core STATIC
  ${core}/status.cpp ${core}/mlp_bank.cpp ${core}/tensor_file.cpp ${MOCAPNET_RUNTIME_SOURCES})
target_include_directories(mocapnet_fuzz_core PUBLIC ${PROJECT_SOURCE_DIR}/core/include)
target_compile_options(mocapnet_fuzz_core PRIVATE ${MOCAPNET_FUZZ_COMPILE} -fsanitize=fuzzer-no-link)
target_link_libraries(mocapnet_fuzz_core PUBLIC Eigen3::Eigen nlohmann_json::nlohmann_json Threads::Threads mocapnet_ceres
                      simdjson::simdjson)

# The service and its ZeroMQ message layer (no HTTP library: the fuzzer
# calls the Service with the parsed body, as the HTTP front does).
set(server ${PROJECT_SOURCE_DIR}/server/src)
include(${PROJECT_SOURCE_DIR}/server/sources.cmake)
add_library(mocapnet_fuzz_server STATIC ${MOCAPNET_SERVICE_SOURCES})
target_include_directories(mocapnet_fuzz_server PUBLIC ${PROJECT_SOURCE_DIR}/server/include ${server}
                           ${PROJECT_SOURCE_DIR}/proto/include)
target_compile_options(mocapnet_fuzz_server PRIVATE ${MOCAPNET_FUZZ_COMPILE} -fsanitize=fuzzer-no-link)
target_link_libraries(mocapnet_fuzz_server PUBLIC mocapnet_fuzz_core cppzmq PkgConfig::HIREDIS)

set(MOCAPNET_FUZZ_TARGETS bvh openpose mmpose csv model service json)
foreach(name IN LISTS MOCAPNET_FUZZ_TARGETS)
  add_executable(${name}_fuzz ${name}_fuzz.cpp)
  target_compile_options(${name}_fuzz PRIVATE ${MOCAPNET_FUZZ_COMPILE} -fsanitize=fuzzer)
  target_link_options(${name}_fuzz PRIVATE ${MOCAPNET_SANITIZERS} -fsanitize=fuzzer)
  target_include_directories(${name}_fuzz PRIVATE ${core})  # test_banks.h
  target_link_libraries(${name}_fuzz PRIVATE mocapnet_fuzz_core)
endforeach()
target_link_libraries(service_fuzz PRIVATE mocapnet_fuzz_server)
