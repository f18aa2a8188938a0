# server/: adapts protobuf <-> core, owns the store, runs digmapd.
find_package(SQLite3 REQUIRED)
find_package(ZLIB REQUIRED)
find_package(OpenSSL REQUIRED)

digmap_library(store
  SOURCES store/sqlite_store.cc store/tile_codec.cc
  DEPS digmap::grid digmap::objects digmap::common absl::status absl::statusor
  PRIVATE_DEPS SQLite::SQLite3 ZLIB::ZLIB absl::strings)

digmap_library(server
  SOURCES config.cc convert.cc daemon.cc flight_service.cc ingest_queue.cc server_info_service.cc
          site_registry.cc site_service.cc
  DEPS digmap::proto digmap::common digmap::store gRPC::grpc++ gRPC::grpc++_reflection
       spdlog::spdlog absl::status absl::statusor absl::strings
  PRIVATE_DEPS OpenSSL::Crypto)

digmap_executable(digmapd SOURCES main.cc DEPS digmap::server)
install(TARGETS digmapd RUNTIME DESTINATION bin)
