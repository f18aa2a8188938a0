# proto/: the digmap v1 API, compiled once into digmap::proto (messages + gRPC stubs).

set(DIGMAP_PROTOS
  digmap/v1/common.proto
  digmap/v1/server.proto
  digmap/v1/site.proto
  digmap/v1/flight.proto
  digmap/v1/detection.proto
  digmap/v1/semantic_map.proto
  digmap/v1/query.proto
  digmap/v1/reloc.proto
  digmap/v1/surface.proto
  digmap/v1/export.proto
  digmap/v1/operations.proto
  grpc/health/v1/health.proto)

set(gen_dir ${CMAKE_CURRENT_BINARY_DIR}/gen)
file(MAKE_DIRECTORY ${gen_dir})
set(gen_srcs)
foreach(proto ${DIGMAP_PROTOS})
  get_filename_component(dir ${proto} DIRECTORY)
  get_filename_component(stem ${proto} NAME_WE)
  set(out ${gen_dir}/${dir}/${stem})
  add_custom_command(
    OUTPUT ${out}.pb.cc ${out}.pb.h ${out}.grpc.pb.cc ${out}.grpc.pb.h
    COMMAND protobuf::protoc
    ARGS --proto_path=${CMAKE_CURRENT_SOURCE_DIR} --cpp_out=${gen_dir} --grpc_out=${gen_dir}
         --plugin=protoc-gen-grpc=$<TARGET_FILE:gRPC::grpc_cpp_plugin> ${proto}
    DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/${proto}
    WORKING_DIRECTORY ${CMAKE_CURRENT_SOURCE_DIR}
    COMMENT "protoc ${proto}")
  list(APPEND gen_srcs ${out}.pb.cc ${out}.grpc.pb.cc)
endforeach()

add_library(digmap_proto ${gen_srcs})
add_library(digmap::proto ALIAS digmap_proto)
target_include_directories(digmap_proto SYSTEM PUBLIC ${gen_dir})
target_compile_features(digmap_proto PUBLIC cxx_std_20)
target_link_libraries(digmap_proto PUBLIC protobuf::libprotobuf gRPC::grpc++)
set(DIGMAP_PROTO_DIR ${CMAKE_CURRENT_SOURCE_DIR} CACHE INTERNAL "proto source root")
