# The protocols' operation table (include/mocapnet/proto/operations.h),
# header-only, used by the server and the client.
add_library(mocapnet_proto INTERFACE)
target_include_directories(mocapnet_proto INTERFACE include)
