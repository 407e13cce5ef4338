# Neural-network core: MlpBank inference, tensor files, offline trainer.
#
# Included from core/CMakeLists.txt. Paths are relative to MOCAPNET_CORE_DIR,
# which defaults to the including directory (core/).
#
# Targets:
#   mocapnet_status      status.cpp (only if no target of that name exists yet)
#   mocapnet_nn          runtime: mlp_bank, tensor_file   (the server links this)
#   mocapnet_nn_offline  trainer and its parts, random numbers (tools only)
#   nn_tests             GoogleTest, if MOCAPNET_BUILD_TESTS
#   nn_portable_tests    the bank tests on mlp_bank.cpp built for plain x86-64
#   mlp_bank_bench       Google Benchmark, if MOCAPNET_BUILD_BENCHMARKS
#
# mocapnet_nn and mocapnet_nn_offline are compiled with -ffp-contract=off:
# the inference kernel's bitwise reproducibility (see mlp_bank.h) and the
# trainer's thread-count independence rely on the compiler not fusing
# multiplies and adds on its own. Never build them with -ffast-math.

if(NOT DEFINED MOCAPNET_CORE_DIR)
  set(MOCAPNET_CORE_DIR ${CMAKE_CURRENT_SOURCE_DIR})
endif()

if(NOT TARGET mocapnet_status)
  add_library(mocapnet_status STATIC ${MOCAPNET_CORE_DIR}/src/status.cpp)
  target_include_directories(mocapnet_status PUBLIC ${MOCAPNET_CORE_DIR}/include)
endif()

add_library(mocapnet_nn STATIC
  ${MOCAPNET_CORE_DIR}/src/mlp_bank.cpp
  ${MOCAPNET_CORE_DIR}/src/tensor_file.cpp
)
target_include_directories(mocapnet_nn PUBLIC ${MOCAPNET_CORE_DIR}/include)
target_link_libraries(mocapnet_nn PUBLIC mocapnet_status Eigen3::Eigen Threads::Threads)
target_compile_options(mocapnet_nn PRIVATE -ffp-contract=off)

add_library(mocapnet_nn_offline STATIC
  ${MOCAPNET_CORE_DIR}/src/offline/random.cpp
  ${MOCAPNET_CORE_DIR}/src/offline/thread_pool.cpp
  ${MOCAPNET_CORE_DIR}/src/offline/encoder_net.cpp
  ${MOCAPNET_CORE_DIR}/src/offline/early_stopping.cpp
  ${MOCAPNET_CORE_DIR}/src/offline/mlp_trainer.cpp
  ${MOCAPNET_CORE_DIR}/src/offline/mlp_trainer_checkpoint.cpp
)
target_link_libraries(mocapnet_nn_offline PUBLIC mocapnet_nn Eigen3::Eigen Threads::Threads)
target_compile_options(mocapnet_nn_offline PRIVATE -ffp-contract=off)

if(MOCAPNET_BUILD_TESTS)
  add_executable(nn_tests
    ${MOCAPNET_CORE_DIR}/src/status_test.cpp
    ${MOCAPNET_CORE_DIR}/src/tensor_file_test.cpp
    ${MOCAPNET_CORE_DIR}/src/mlp_bank_test.cpp
    ${MOCAPNET_CORE_DIR}/src/offline/random_test.cpp
    ${MOCAPNET_CORE_DIR}/src/offline/thread_pool_test.cpp
    ${MOCAPNET_CORE_DIR}/src/offline/encoder_net_test.cpp
    ${MOCAPNET_CORE_DIR}/src/offline/early_stopping_test.cpp
    ${MOCAPNET_CORE_DIR}/src/offline/mlp_trainer_test.cpp
  )
  target_link_libraries(nn_tests PRIVATE mocapnet_nn_offline mocapnet_nn GTest::gtest_main)
  gtest_discover_tests(nn_tests DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 300)

  # The portable fallback: the same inference code built for plain x86-64
  # (no AVX2, FMA or AVX-512: the scalar kernels) and the same bank tests, so
  # the scalar path, like the SIMD one, must match the documented arithmetic
  # of every weight kind bit for bit (and hence the SIMD path).
  add_library(mocapnet_nn_portable STATIC
    ${MOCAPNET_CORE_DIR}/src/mlp_bank.cpp
    ${MOCAPNET_CORE_DIR}/src/tensor_file.cpp
  )
  target_include_directories(mocapnet_nn_portable PUBLIC ${MOCAPNET_CORE_DIR}/include)
  target_link_libraries(mocapnet_nn_portable PUBLIC mocapnet_status Threads::Threads)
  target_compile_options(mocapnet_nn_portable PRIVATE -ffp-contract=off -march=x86-64)
  add_executable(nn_portable_tests ${MOCAPNET_CORE_DIR}/src/mlp_bank_test.cpp)
  target_compile_options(nn_portable_tests PRIVATE -march=x86-64)
  target_link_libraries(nn_portable_tests PRIVATE mocapnet_nn_portable GTest::gtest_main)
  gtest_discover_tests(nn_portable_tests TEST_PREFIX portable. DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 300)
endif()

if(MOCAPNET_BUILD_BENCHMARKS)
  add_executable(mlp_bank_bench ${MOCAPNET_CORE_DIR}/../bench/mlp_bank_bench.cpp)
  target_link_libraries(mlp_bank_bench PRIVATE mocapnet_nn_offline mocapnet_nn benchmark::benchmark)
endif()
