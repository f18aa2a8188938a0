# server/: adapts protobuf <-> core, owns the store, runs digmapd.
find_package(SQLite3 REQUIRED)
find_package(ZLIB REQUIRED)
# libdeflate (Debian: libdeflate-dev, pulled in by libgdal-dev / libtiff-dev; runtime
# libdeflate0 by libtiff6): zlib-format tiles at several times zlib's speed. No CMake
# config ships with it.
find_path(LIBDEFLATE_INCLUDE_DIR libdeflate.h REQUIRED)
find_library(LIBDEFLATE_LIBRARY deflate REQUIRED)
add_library(digmap_libdeflate INTERFACE)
target_include_directories(digmap_libdeflate SYSTEM INTERFACE ${LIBDEFLATE_INCLUDE_DIR})
target_link_libraries(digmap_libdeflate INTERFACE ${LIBDEFLATE_LIBRARY})
find_package(OpenSSL REQUIRED)

digmap_library(store
  SOURCES store/sqlite_store.cc store/tile_codec.cc
  DEPS digmap::grid digmap::objects digmap::common absl::status absl::statusor
  PRIVATE_DEPS SQLite::SQLite3 digmap_libdeflate absl::strings)

digmap_library(server
  SOURCES config.cc convert.cc daemon.cc detection_service.cc flight_service.cc model_files.cc
          ingest_queue.cc model_provider.cc pipeline_processor.cc query_service.cc
          reloc_service.cc semantic_map_service.cc server_info_service.cc site_models.cc
          site_registry.cc site_service.cc surface_models.cc surface_service.cc
  DEPS digmap::proto digmap::common digmap::store digmap::fuse digmap::plan digmap::reloc
       digmap::render digmap::pipeline digmap::io gRPC::grpc++ gRPC::grpc++_reflection
       spdlog::spdlog absl::status absl::statusor absl::strings
  PRIVATE_DEPS OpenSSL::Crypto)

digmap_executable(digmapd SOURCES main.cc DEPS digmap::server)
install(TARGETS digmapd RUNTIME DESTINATION bin)
