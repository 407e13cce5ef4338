# mocapnet-client: the client library (mocapnet_client), its binary and tests.
find_package(PkgConfig REQUIRED)
pkg_check_modules(HTTPLIB REQUIRED IMPORTED_TARGET cpp-httplib)
find_package(cppzmq REQUIRED)

add_library(mocapnet_client
  src/connection.cpp
  src/http_connection.cpp
  src/zmq_connection.cpp
  src/pipeline.cpp
  src/session.cpp
  src/remote.cpp
  src/loadtest.cpp
)
target_include_directories(mocapnet_client PUBLIC include PRIVATE src)
target_link_libraries(mocapnet_client PUBLIC mocapnet_runtime nlohmann_json::nlohmann_json
                      PRIVATE mocapnet_offline mocapnet_proto PkgConfig::HTTPLIB cppzmq Threads::Threads)

add_executable(mocapnet-client
  src/main.cpp
  src/cli.cpp
  src/cmd_convert.cpp
  src/cmd_stream.cpp
  src/cmd_loadtest.cpp
)
target_link_libraries(mocapnet-client PRIVATE mocapnet_client mocapnet_input_options Threads::Threads)

if(MOCAPNET_BUILD_TESTS)
  add_executable(client_tests src/client_test.cpp)
  target_include_directories(client_tests PRIVATE src ${PROJECT_SOURCE_DIR}/server/src ${PROJECT_SOURCE_DIR}/tests)
  target_compile_definitions(client_tests PRIVATE MOCAPNET_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
                             MOCAPNET_BIN="$<TARGET_FILE:mocapnet>" MOCAPNET_CLIENT_BIN="$<TARGET_FILE:mocapnet-client>")
  target_link_libraries(client_tests PRIVATE mocapnet_client mocapnet_server mocapnet_offline mocapnet_proto PkgConfig::HTTPLIB cppzmq
                        GTest::gtest_main)
  add_dependencies(client_tests mocapnet mocapnet-client)
  gtest_discover_tests(client_tests DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 300)
endif()
