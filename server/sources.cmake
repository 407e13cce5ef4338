# The service's source files apart from the HTTP front, in one place:
# server/CMakeLists.txt builds mocapnet_server from them (plus http_front.cpp
# and server.cpp) and fuzz/ compiles them again with the sanitizers.
set(MOCAPNET_SERVICE_SOURCES
  access.cpp
  batcher.cpp
  events.cpp
  frame_reply.cpp
  json_text.cpp
  log.cpp
  metrics.cpp
  redis_store.cpp
  request.cpp
  service.cpp
  sessions.cpp
  tracked_motion.cpp
  zmq_front.cpp
)
list(TRANSFORM MOCAPNET_SERVICE_SOURCES PREPEND ${CMAKE_CURRENT_LIST_DIR}/src/)
