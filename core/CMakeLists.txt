# The neural-network core (mocapnet_status, mocapnet_nn, mocapnet_nn_offline,
# nn_tests, mlp_bank_bench).
include(nn.cmake)

# Runtime: what inference needs (the server links only this).
include(sources.cmake)
add_library(mocapnet_runtime ${MOCAPNET_RUNTIME_SOURCES})
target_include_directories(mocapnet_runtime PUBLIC include)
target_link_libraries(mocapnet_runtime PUBLIC mocapnet_nn mocapnet_status Eigen3::Eigen
                      nlohmann_json::nlohmann_json PRIVATE Threads::Threads mocapnet_ceres simdjson::simdjson)

# Offline: dataset generation, training, evaluation (tools only).
add_library(mocapnet_offline
  src/offline/dataset.cpp
  src/offline/procedural.cpp
  src/offline/evaluate.cpp
  src/offline/sequence_evaluate.cpp
  src/offline/scenes.cpp
  src/offline/ensemble_trainer.cpp
  src/offline/asf_amc.cpp
  src/offline/retarget.cpp
  src/offline/reprojection.cpp
)
target_link_libraries(mocapnet_offline PUBLIC mocapnet_runtime mocapnet_nn_offline Threads::Threads
                      PRIVATE nlohmann_json::nlohmann_json)

# The option parser of every command-line program (mocapnet, the server, the client).
# getpid() without a system call, linked into the server and the client
# executables (core/include/mocapnet/cached_getpid.h).
add_library(mocapnet_cached_getpid OBJECT src/cached_getpid.cpp)
target_include_directories(mocapnet_cached_getpid PUBLIC include)

add_library(mocapnet_args tools/args.cpp)
target_include_directories(mocapnet_args PUBLIC tools)
target_link_libraries(mocapnet_args PUBLIC mocapnet_status)
# --coordinates, --fov, --focal: shared by mocapnet and mocapnet-client.
add_library(mocapnet_input_options tools/input_options.cpp)
target_link_libraries(mocapnet_input_options PUBLIC mocapnet_args mocapnet_runtime)

add_executable(mocapnet
  tools/mocapnet.cpp
  tools/motion_options.cpp
  tools/cmd_inspect.cpp
  tools/cmd_synth.cpp
  tools/cmd_train.cpp
  tools/cmd_convert.cpp
  tools/cmd_bench.cpp
  tools/cmd_eval.cpp
  tools/cmd_track_eval.cpp
  tools/model_options.cpp
  tools/temporal_options.cpp
  tools/cmd_retarget.cpp
  tools/cmd_limits.cpp
  tools/refine_options.cpp
)
target_compile_definitions(mocapnet PRIVATE MOCAPNET_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
target_link_libraries(mocapnet PRIVATE mocapnet_offline mocapnet_runtime mocapnet_args mocapnet_input_options)

if(MOCAPNET_BUILD_TESTS)
  add_executable(core_tests
    src/armature_test.cpp
    src/bvh_test.cpp
    src/kinematics_test.cpp
    src/keypoints_test.cpp
    src/keypoint_json_test.cpp
    src/json_fast_parse_test.cpp
    src/cached_getpid_test.cpp
    src/openpose_names_test.cpp
    src/openpose_json_test.cpp
    src/mmpose_json_test.cpp
    src/keypoint_csv_test.cpp
    src/keypoint_io_test.cpp
    src/nsdm_test.cpp
    src/offline/dataset_test.cpp
    src/offline/evaluate_test.cpp
    src/offline/asf_amc_test.cpp
    src/offline/retarget_test.cpp
    src/pose_model_test.cpp
    src/sequence_test.cpp
    src/temporal_test.cpp
    src/refine_test.cpp
    src/proportions_test.cpp
    src/assignment_test.cpp
    src/thread_annotations_test.cpp
    src/tracking_test.cpp
    src/multi_person_test.cpp
    src/floor_test.cpp
    src/models_folder_test.cpp
    src/offline/scenes_test.cpp
    src/offline/reprojection_test.cpp
  )
  target_link_libraries(core_tests PRIVATE mocapnet_offline mocapnet_runtime mocapnet_cached_getpid GTest::gtest_main nlohmann_json::nlohmann_json)
  gtest_discover_tests(core_tests DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 120)
endif()
