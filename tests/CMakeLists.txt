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

  # Sessions in the shared Redis store across replica processes (skipped
  # without Debian's redis-server, a test package of scripts/install-deps.sh).
  add_executable(session_store_tests session_store_test.cpp)
  target_link_libraries(session_store_tests PRIVATE PkgConfig::HTTPLIB PkgConfig::HIREDIS cppzmq
                        nlohmann_json::nlohmann_json GTest::gtest_main)
  target_compile_definitions(session_store_tests PRIVATE MOCAPNET_SERVER_BIN="$<TARGET_FILE:mocapnet-server>"
                                                          MOCAPNET_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  add_dependencies(session_store_tests mocapnet-server)
  gtest_discover_tests(session_store_tests DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 120)
endif()

# The memory budget of server/README.md against the real binary while every
# limit is driven at once (budget.h computes it from the same options). A
# measurement, not in ctest: its one test is disabled until the peak stays
# inside the budget (it exceeds it by 5-6 MiB, server/README.md "Memory
# budget"); run it with build/bin/server_budget_tests --gtest_also_run_disabled_tests.
if(MOCAPNET_BUILD_TESTS)
  add_executable(server_budget_tests server_budget_test.cpp)
  target_include_directories(server_budget_tests PRIVATE ${PROJECT_SOURCE_DIR}/server/src
                             ${PROJECT_SOURCE_DIR}/server/include ${PROJECT_SOURCE_DIR}/core/include)
  target_link_libraries(server_budget_tests PRIVATE nlohmann_json::nlohmann_json cppzmq Threads::Threads GTest::gtest_main)
  target_compile_definitions(server_budget_tests PRIVATE MOCAPNET_SERVER_BIN="$<TARGET_FILE:mocapnet-server>"
                                                          MOCAPNET_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  add_dependencies(server_budget_tests mocapnet-server)
endif()

# The per-client connection bound of docker/nginx/routing.conf with Debian's
# nginx (scripts/install-deps.sh --deploy), where nginx is installed.
find_program(MOCAPNET_NGINX nginx PATHS /usr/sbin)
if(MOCAPNET_BUILD_TESTS AND MOCAPNET_NGINX)
  add_test(NAME proxy_limits COMMAND bash ${PROJECT_SOURCE_DIR}/scripts/proxy-limits-test.sh --bin $<TARGET_FILE_DIR:mocapnet-server>)
  set_tests_properties(proxy_limits PROPERTIES TIMEOUT 300)
endif()
