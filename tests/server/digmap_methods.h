// Every method of every service in package digmap.v1, by full gRPC name
// ("/digmap.v1.SiteService/CreateSite"), from the generated DescriptorPool: every proto file
// linked into the binary, so a new file (a new service) is found without naming it here.
#pragma once

#include <google/protobuf/descriptor.h>
#include <google/protobuf/descriptor_database.h>

#include <set>
#include <string>
#include <vector>

namespace digmap::server {

inline std::set<std::string> DigmapV1Methods() {
  std::vector<std::string> files;
  google::protobuf::DescriptorPool::internal_generated_database()->FindAllFileNames(&files);
  std::set<std::string> methods;
  const auto* pool = google::protobuf::DescriptorPool::generated_pool();
  for (const std::string& name : files) {
    const google::protobuf::FileDescriptor* file = pool->FindFileByName(name);
    if (file == nullptr || file->package() != "digmap.v1") continue;
    for (int s = 0; s < file->service_count(); ++s) {
      const auto* service = file->service(s);
      for (int m = 0; m < service->method_count(); ++m) {
        methods.insert("/" + service->full_name() + "/" + service->method(m)->name());
      }
    }
  }
  return methods;
}

}  // namespace digmap::server
