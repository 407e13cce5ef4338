# The runtime's own source files (what inference needs), in one place:
# core/CMakeLists.txt builds mocapnet_runtime from them and fuzz/ compiles
# them again with the sanitizers. A new runtime .cpp goes here only.
set(MOCAPNET_RUNTIME_SOURCES
  armature.cpp
  bvh.cpp
  kinematics.cpp
  camera.cpp
  keypoints.cpp
  keypoint_io.cpp
  keypoint_read.cpp
  keypoint_json.cpp
  json_fast_parse.cpp
  openpose_names.cpp
  openpose_json.cpp
  mmpose_json.cpp
  keypoint_csv.cpp
  observable_points.cpp
  nsdm.cpp
  pose_model.cpp
  estimator.cpp
  sequence.cpp
  sequence_motion.cpp
  temporal.cpp
  proportions.cpp
  refine.cpp
  assignment.cpp
  tracking.cpp
  multi_person.cpp
  floor.cpp
  models_folder.cpp
)
list(TRANSFORM MOCAPNET_RUNTIME_SOURCES PREPEND ${CMAKE_CURRENT_LIST_DIR}/src/)
# The last place of the models-folder rule (models_folder.h), for every
# target that compiles these sources (source file properties are per directory).
set_source_files_properties(${CMAKE_CURRENT_LIST_DIR}/src/models_folder.cpp PROPERTIES
                            COMPILE_DEFINITIONS MOCAPNET_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
