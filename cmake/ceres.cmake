# Ceres Solver for the refinement (core/src/refine.cpp), Debian's libceres-dev.
# Its CeresConfig names the static libceres.a, whose Eigen template code is
# built for SSE2 and would be linked in place of the project's own (-march
# builds, larger alignment): the mismatched aligned allocation crashed the
# trainer's destructors. So link the shared libceres.so, which keeps its
# Eigen code to itself, as the target mocapnet_ceres.
find_package(Ceres REQUIRED)
find_library(MOCAPNET_CERES_SHARED NAMES libceres.so REQUIRED)
add_library(mocapnet_ceres INTERFACE)
target_include_directories(mocapnet_ceres SYSTEM INTERFACE $<TARGET_PROPERTY:Ceres::ceres,INTERFACE_INCLUDE_DIRECTORIES>)
target_link_libraries(mocapnet_ceres INTERFACE ${MOCAPNET_CERES_SHARED} glog::glog Eigen3::Eigen)
