# digmap: the command-line client (every RPC as a subcommand).
digmap_executable(digmap SOURCES digmap_cli.cc DEPS digmap::proto gRPC::grpc++ absl::status absl::strings)
install(TARGETS digmap RUNTIME DESTINATION bin)
