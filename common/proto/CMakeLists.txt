# common/proto: the wire (envelope over multipart ZeroMQ) and CURVE security. No engine.
add_library(powdem_proto STATIC src/envelope.cpp src/security.cpp)
target_include_directories(powdem_proto PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(powdem_proto
  PUBLIC cppzmq nlohmann_json::nlohmann_json powdem_options
  PRIVATE spdlog::spdlog powdem_warnings
  # only io/json_text (the strict JSON parser shared with spec files); engine-free
  powdem_io)
