# mocapnet-client: the client library (mocapnet_client), its binary and tests.
find_package(PkgConfig REQUIRED)
pkg_check_modules(HTTPLIB REQUIRED IMPORTED_TARGET cpp-httplib)
find_package(cppzmq REQUIRED)

# The generated walk the client sends without a keypoint file, written at
# build time by a project tool (the training generator stays out of the client library).
add_executable(mocapnet-walk-fixture tools/walk_fixture.cpp)
target_link_libraries(mocapnet-walk-fixture PRIVATE mocapnet_offline)
add_custom_command(OUTPUT ${CMAKE_CURRENT_BINARY_DIR}/generated/walk_frames.inc
                   COMMAND ${CMAKE_COMMAND} -E make_directory ${CMAKE_CURRENT_BINARY_DIR}/generated
                   COMMAND mocapnet-walk-fixture ${CMAKE_CURRENT_BINARY_DIR}/generated/walk_frames.inc
                   DEPENDS mocapnet-walk-fixture VERBATIM)

add_library(mocapnet_client
  src/connection.cpp
  src/http_connection.cpp
  src/zmq_connection.cpp
  src/pipeline.cpp
  src/session.cpp
  src/remote.cpp
  src/loadtest.cpp
  src/walk_frames.cpp
  ${CMAKE_CURRENT_BINARY_DIR}/generated/walk_frames.inc
)
target_include_directories(mocapnet_client PUBLIC include PRIVATE src ${CMAKE_CURRENT_BINARY_DIR}/generated)
target_link_libraries(mocapnet_client PUBLIC mocapnet_runtime nlohmann_json::nlohmann_json
                      PRIVATE mocapnet_proto PkgConfig::HTTPLIB cppzmq Threads::Threads)

add_executable(mocapnet-client
  src/main.cpp
  src/cli.cpp
  src/cmd_convert.cpp
  src/cmd_stream.cpp
  src/cmd_loadtest.cpp
)
target_link_libraries(mocapnet-client PRIVATE mocapnet_client mocapnet_input_options mocapnet_cached_getpid Threads::Threads)

if(MOCAPNET_BUILD_TESTS)
  add_executable(client_tests src/client_test.cpp)
  target_include_directories(client_tests PRIVATE src ${PROJECT_SOURCE_DIR}/server/src ${PROJECT_SOURCE_DIR}/tests/support)
  target_compile_definitions(client_tests PRIVATE MOCAPNET_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
                             MOCAPNET_BIN="$<TARGET_FILE:mocapnet>" MOCAPNET_CLIENT_BIN="$<TARGET_FILE:mocapnet-client>")
  target_link_libraries(client_tests PRIVATE mocapnet_client mocapnet_server mocapnet_proto PkgConfig::HTTPLIB cppzmq
                        GTest::gtest_main)
  add_dependencies(client_tests mocapnet mocapnet-client)
  gtest_discover_tests(client_tests DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 300)
endif()
