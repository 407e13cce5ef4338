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
)
list(TRANSFORM MOCAPNET_RUNTIME_SOURCES PREPEND ${CMAKE_CURRENT_LIST_DIR}/src/)
