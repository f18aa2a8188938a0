# server/: adapts protobuf <-> core, owns the store, runs digmapd.

digmap_library(server
  SOURCES config.cc daemon.cc server_info_service.cc
  DEPS digmap::proto digmap::common gRPC::grpc++ gRPC::grpc++_reflection spdlog::spdlog
       absl::status absl::statusor absl::strings)

digmap_executable(digmapd SOURCES main.cc DEPS digmap::server)
install(TARGETS digmapd RUNTIME DESTINATION bin)
