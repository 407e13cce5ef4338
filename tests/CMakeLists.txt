# Integration and end-to-end tests (real files, real processes, real sockets).
# Their helpers, and the servers' and client's test helpers, are in support/.
if(MOCAPNET_BUILD_TESTS)
  add_executable(cli_tests cli_test.cpp)
  target_include_directories(cli_tests PRIVATE support)
  target_link_libraries(cli_tests PRIVATE mocapnet_runtime GTest::gtest_main nlohmann_json::nlohmann_json)
  target_compile_definitions(cli_tests PRIVATE MOCAPNET_BIN="$<TARGET_FILE:mocapnet>"
                                                MOCAPNET_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  add_dependencies(cli_tests mocapnet)
  gtest_discover_tests(cli_tests DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 300)

  add_executable(server_process_tests server_process_test.cpp)
  target_include_directories(server_process_tests PRIVATE support)
  target_link_libraries(server_process_tests PRIVATE PkgConfig::HTTPLIB nlohmann_json::nlohmann_json GTest::gtest_main)
  target_compile_definitions(server_process_tests PRIVATE MOCAPNET_SERVER_BIN="$<TARGET_FILE:mocapnet-server>"
                                                           MOCAPNET_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  add_dependencies(server_process_tests mocapnet-server)
  gtest_discover_tests(server_process_tests DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 300)

  # Sessions in the shared Redis store across replica processes (skipped
  # without Debian's redis-server, a test package of scripts/install-deps.sh).
  add_executable(session_store_tests session_store_test.cpp)
  target_include_directories(session_store_tests PRIVATE support)
  target_link_libraries(session_store_tests PRIVATE PkgConfig::HTTPLIB PkgConfig::HIREDIS cppzmq
                        nlohmann_json::nlohmann_json GTest::gtest_main)
  target_compile_definitions(session_store_tests PRIVATE MOCAPNET_SERVER_BIN="$<TARGET_FILE:mocapnet-server>"
                                                          MOCAPNET_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  add_dependencies(session_store_tests mocapnet-server)
  gtest_discover_tests(session_store_tests DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 120)
endif()

# The memory budget of server/README.md against the real binary while every
# limit is driven at once (budget.h computes it from the same options). It
# measures the server's peak memory, so it runs alone.
if(MOCAPNET_BUILD_TESTS)
  add_executable(server_budget_tests server_budget_test.cpp)
  target_include_directories(server_budget_tests PRIVATE support ${PROJECT_SOURCE_DIR}/server/src
                             ${PROJECT_SOURCE_DIR}/server/include ${PROJECT_SOURCE_DIR}/core/include)
  target_link_libraries(server_budget_tests PRIVATE nlohmann_json::nlohmann_json cppzmq Threads::Threads GTest::gtest_main)
  target_compile_definitions(server_budget_tests PRIVATE MOCAPNET_SERVER_BIN="$<TARGET_FILE:mocapnet-server>"
                                                          MOCAPNET_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  add_dependencies(server_budget_tests mocapnet-server)
  gtest_discover_tests(server_budget_tests DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 300 RUN_SERIAL TRUE)
endif()

# The per-client connection bound of docker/nginx/routing.conf with Debian's
# nginx (scripts/install-deps.sh --deploy), where nginx is installed.
find_program(MOCAPNET_NGINX nginx PATHS /usr/sbin)
if(MOCAPNET_BUILD_TESTS AND MOCAPNET_NGINX)
  add_test(NAME proxy_limits COMMAND bash ${PROJECT_SOURCE_DIR}/scripts/proxy-limits-test.sh --bin $<TARGET_FILE_DIR:mocapnet-server>)
  set_tests_properties(proxy_limits PROPERTIES TIMEOUT 300)
endif()

# The browser viewer in Debian's chromium against the real server
# (scripts/viewer-test.sh; skipped, and says why, without chromium, node or
# viewer/node_modules).
if(MOCAPNET_BUILD_TESTS)
  add_test(NAME viewer_browser COMMAND bash ${PROJECT_SOURCE_DIR}/scripts/viewer-test.sh --bin $<TARGET_FILE_DIR:mocapnet-server>)
  set_tests_properties(viewer_browser PROPERTIES TIMEOUT 120 SKIP_RETURN_CODE 77)
endif()
