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
# cpp-httplib (Debian: libcpp-httplib-dev): the Prometheus /metrics endpoint.
find_package(PkgConfig REQUIRED)
pkg_check_modules(HTTPLIB REQUIRED IMPORTED_TARGET cpp-httplib)

# digmap_server_libs(<suffix> [FLAGS ...]): digmap_store<suffix> and digmap_server<suffix>
# (aliases digmap::store<suffix>, digmap::server<suffix>) from the server's sources, compiled
# with FLAGS; an executable linking them links with FLAGS too. The plain ones have no
# suffix; DIGMAP_SANITIZER_TESTS adds _asan and _tsan builds of just these two for the
# stress test (the core libraries they link stay as they are).
function(digmap_server_libs suffix)
  cmake_parse_arguments(ARG "" "" "FLAGS" ${ARGN})
  digmap_library(store${suffix}
    SOURCES store/sqlite_store.cc store/tile_codec.cc
    DEPS digmap::grid digmap::objects digmap::common absl::status absl::statusor
         absl::synchronization absl::time
    PRIVATE_DEPS SQLite::SQLite3 digmap_libdeflate absl::strings)
  digmap_library(server${suffix}
    SOURCES access.cc call_context.cc config.cc convert.cc daemon.cc detection_service.cc
            export_service.cc flight_service.cc ingest_queue.cc memory_guard.cc metrics.cc
            model_files.cc
            model_provider.cc operations_service.cc
            pipeline_processor.cc query_service.cc reloc_service.cc semantic_map_service.cc
            server_info_service.cc services.cc site_model.cc site_queries.cc site_service.cc
            site_snapshot.cc site_state.cc
            surface_models.cc surface_service.cc
    DEPS digmap::proto digmap::common digmap::store${suffix} digmap::fuse digmap::plan
         digmap::reloc digmap::render digmap::pipeline digmap::io digmap::sitemap digmap::export_gis
         gRPC::grpc++
         gRPC::grpc++_reflection spdlog::spdlog absl::status absl::statusor absl::strings
         absl::synchronization absl::time
    PRIVATE_DEPS OpenSSL::Crypto PkgConfig::HTTPLIB absl::str_format)
  if(ARG_FLAGS)
    foreach(target digmap_store${suffix} digmap_server${suffix})
      target_compile_options(${target} PRIVATE ${ARG_FLAGS})
      target_link_options(${target} INTERFACE ${ARG_FLAGS})
    endforeach()
  endif()
endfunction()

digmap_server_libs("")
if(DIGMAP_SANITIZER_TESTS)
  digmap_server_libs(_asan FLAGS -fsanitize=address -fno-omit-frame-pointer)
  digmap_server_libs(_tsan FLAGS -fsanitize=thread)
endif()

digmap_executable(digmapd SOURCES main.cc token_cli.cc DEPS digmap::server)
install(TARGETS digmapd RUNTIME DESTINATION bin)
