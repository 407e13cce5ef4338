# Google Benchmark programs (never run by the tests).
add_executable(dataset_bench dataset_bench.cpp)
target_link_libraries(dataset_bench PRIVATE mocapnet_offline benchmark::benchmark)
