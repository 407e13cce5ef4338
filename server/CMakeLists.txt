# mocapnet-server: the service library (mocapnet_server), its binary and tests.
include(sources.cmake)
add_library(mocapnet_server ${MOCAPNET_SERVICE_SOURCES} src/http_front.cpp src/http_wire.cpp src/server.cpp
            src/viewer_files.cpp)
target_include_directories(mocapnet_server PUBLIC include PRIVATE src)
target_link_libraries(mocapnet_server PUBLIC mocapnet_runtime nlohmann_json::nlohmann_json
                      PRIVATE mocapnet_proto PkgConfig::HTTPLIB PkgConfig::HIREDIS cppzmq Threads::Threads)

add_executable(mocapnet-server src/main.cpp)
target_include_directories(mocapnet-server PRIVATE src)
target_compile_definitions(mocapnet-server PRIVATE MOCAPNET_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
target_link_libraries(mocapnet-server PRIVATE mocapnet_server mocapnet_args mocapnet_cached_getpid Threads::Threads)

if(MOCAPNET_BUILD_TESTS)
  add_executable(server_tests
    src/batcher_test.cpp
    src/events_test.cpp
    src/viewer_files_test.cpp
    src/fault_test.cpp
    src/frame_reply_test.cpp
    src/json_text_test.cpp
    src/people_test.cpp
    src/hardening_test.cpp
    src/http_front_test.cpp
    src/proto_test.cpp
    src/redis_store_test.cpp
    src/request_test.cpp
    src/sessions_test.cpp
    src/server_test.cpp
    src/zmq_front_test.cpp
  )
  target_include_directories(server_tests PRIVATE src ${PROJECT_SOURCE_DIR}/tests/support)
  target_compile_definitions(server_tests PRIVATE MOCAPNET_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  target_link_libraries(server_tests PRIVATE mocapnet_server mocapnet_offline mocapnet_proto PkgConfig::HTTPLIB cppzmq
                        GTest::gtest_main)
  gtest_discover_tests(server_tests DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 300)

  # The attacks of issue 25 against the real binary (scripts/abuse.sh; --short in CI).
  add_executable(mocapnet-abuse src/abuse.cpp)
  target_include_directories(mocapnet-abuse PRIVATE src include ${PROJECT_SOURCE_DIR}/tests/support)
  target_link_libraries(mocapnet-abuse PRIVATE mocapnet_args nlohmann_json::nlohmann_json PkgConfig::HTTPLIB cppzmq
                        Threads::Threads)
  add_dependencies(mocapnet-abuse mocapnet-server)
  add_test(NAME abuse_short COMMAND bash ${PROJECT_SOURCE_DIR}/scripts/abuse.sh --short --bin $<TARGET_FILE_DIR:mocapnet-server>)
  set_tests_properties(abuse_short PROPERTIES TIMEOUT 240)
endif()

if(MOCAPNET_BUILD_BENCHMARKS)
  add_executable(request_bench src/request_bench.cpp)
  target_include_directories(request_bench PRIVATE src ${PROJECT_SOURCE_DIR}/tests/support)
  target_compile_definitions(request_bench PRIVATE MOCAPNET_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  target_link_libraries(request_bench PRIVATE mocapnet_server mocapnet_offline benchmark::benchmark)
endif()

# Frames/s per person through a real server (server/README.md, "Several people"); uses the test clients.
if(MOCAPNET_BUILD_BENCHMARKS AND MOCAPNET_BUILD_TESTS)
  add_executable(people_bench src/people_bench.cpp)
  target_include_directories(people_bench PRIVATE src ${PROJECT_SOURCE_DIR}/tests/support)
  target_compile_definitions(people_bench PRIVATE MOCAPNET_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  target_link_libraries(people_bench PRIVATE mocapnet_server mocapnet_offline PkgConfig::HTTPLIB cppzmq GTest::gtest
                        benchmark::benchmark)
endif()
