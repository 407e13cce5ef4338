# Google Benchmark programs (never run by the tests).
add_executable(dataset_bench dataset_bench.cpp)
target_link_libraries(dataset_bench PRIVATE mocapnet_offline benchmark::benchmark)
add_executable(refine_bench refine_bench.cpp)
target_compile_definitions(refine_bench PRIVATE MOCAPNET_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
target_link_libraries(refine_bench PRIVATE mocapnet_runtime benchmark::benchmark)
