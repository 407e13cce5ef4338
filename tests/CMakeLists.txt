# Integration and end-to-end tests (real files, real processes, real sockets).
if(MOCAPNET_BUILD_TESTS)
  add_executable(cli_tests cli_test.cpp)
  target_link_libraries(cli_tests PRIVATE mocapnet_runtime GTest::gtest_main nlohmann_json::nlohmann_json)
  target_compile_definitions(cli_tests PRIVATE MOCAPNET_BIN="$<TARGET_FILE:mocapnet>"
                                                MOCAPNET_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  add_dependencies(cli_tests mocapnet)
  gtest_discover_tests(cli_tests DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 300)

  add_executable(server_process_tests server_process_test.cpp)
  target_link_libraries(server_process_tests PRIVATE PkgConfig::HTTPLIB nlohmann_json::nlohmann_json GTest::gtest_main)
  target_compile_definitions(server_process_tests PRIVATE MOCAPNET_SERVER_BIN="$<TARGET_FILE:mocapnet-server>"
                                                           MOCAPNET_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  add_dependencies(server_process_tests mocapnet-server)
  gtest_discover_tests(server_process_tests DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 300)
endif()
