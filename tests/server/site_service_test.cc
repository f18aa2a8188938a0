// SiteService through a real gRPC channel to an in-process server on loopback, on a
// SiteState over an in-memory store.
#include "server/site_service.h"

#include <grpcpp/grpcpp.h>
#include <gtest/gtest.h>

#include "tests/server/test_sites.h"

namespace digmap::server {
namespace {

class SiteServiceTest : public ::testing::Test {
 protected:
  void SetUp() override {
    service_ = std::make_unique<SiteService>(*sites_.state);
    grpc::ServerBuilder b;
    int port = 0;
    b.AddListeningPort("127.0.0.1:0", grpc::InsecureServerCredentials(), &port);
    b.RegisterService(service_.get());
    server_ = b.BuildAndStart();
    ASSERT_GT(port, 0);
    stub_ = v1::SiteService::NewStub(
        grpc::CreateChannel("127.0.0.1:" + std::to_string(port), grpc::InsecureChannelCredentials()));
  }
  void TearDown() override { server_->Shutdown(std::chrono::system_clock::now()); }

  static v1::CreateSiteRequest ValidRequest(const std::string& name = "sanbongi") {
    v1::CreateSiteRequest r;
    r.set_name(name);
    auto* g = r.mutable_grid();
    g->set_crs("EPSG:6691");
    g->set_origin_x(381000.0);
    g->set_origin_y(3951000.0);
    g->set_cell_size(0.25);
    g->set_rows(800);
    g->set_cols(1000);
    return r;
  }

  grpc::Status Create(const v1::CreateSiteRequest& req, v1::Site* out) {
    grpc::ClientContext ctx;
    return stub_->CreateSite(&ctx, req, out);
  }

  testing::TestSites sites_;
  std::unique_ptr<SiteService> service_;
  std::unique_ptr<grpc::Server> server_;
  std::unique_ptr<v1::SiteService::Stub> stub_;
};

TEST_F(SiteServiceTest, CreateGetListDelete) {
  v1::Site site;
  ASSERT_TRUE(Create(ValidRequest(), &site).ok());
  EXPECT_GT(site.id(), 0);
  EXPECT_EQ(site.vehicles_size(), 3);  // defaults
  // Default entrance: middle of the south edge, heading north.
  EXPECT_DOUBLE_EQ(site.entrance().x(), 381000.0 + 125.0);
  EXPECT_DOUBLE_EQ(site.entrance().y(), 3951000.125);

  grpc::ClientContext ctx;
  v1::GetSiteRequest get;
  get.set_site_id(site.id());
  v1::Site got;
  ASSERT_TRUE(stub_->GetSite(&ctx, get, &got).ok());
  EXPECT_EQ(got.name(), "sanbongi");
  EXPECT_DOUBLE_EQ(got.grid().origin_y(), 3951000.0);

  grpc::ClientContext ctx2;
  v1::ListSitesResponse list;
  ASSERT_TRUE(stub_->ListSites(&ctx2, {}, &list).ok());
  EXPECT_EQ(list.sites_size(), 1);

  grpc::ClientContext ctx3;
  v1::DeleteSiteRequest del;
  del.set_site_id(site.id());
  v1::DeleteSiteResponse del_resp;
  ASSERT_TRUE(stub_->DeleteSite(&ctx3, del, &del_resp).ok());
  grpc::ClientContext ctx4;
  EXPECT_EQ(stub_->GetSite(&ctx4, get, &got).error_code(), grpc::StatusCode::NOT_FOUND);
  grpc::ClientContext ctx5;
  EXPECT_EQ(stub_->DeleteSite(&ctx5, del, &del_resp).error_code(), grpc::StatusCode::NOT_FOUND);
}

TEST_F(SiteServiceTest, BadInputGetsPreciseCodes) {
  v1::Site out;
  ASSERT_TRUE(Create(ValidRequest(), &out).ok());
  EXPECT_EQ(Create(ValidRequest(), &out).error_code(), grpc::StatusCode::ALREADY_EXISTS);

  struct Case {
    const char* what;
    std::function<void(v1::CreateSiteRequest&)> mutate;
    grpc::StatusCode code;
  };
  const std::vector<Case> cases = {
      {"empty name", [](auto& r) { r.set_name(""); }, grpc::StatusCode::INVALID_ARGUMENT},
      {"no grid", [](auto& r) { r.clear_grid(); }, grpc::StatusCode::INVALID_ARGUMENT},
      {"NaN origin", [](auto& r) { r.mutable_grid()->set_origin_x(std::nan("")); },
       grpc::StatusCode::INVALID_ARGUMENT},
      {"zero cell", [](auto& r) { r.mutable_grid()->set_cell_size(0); },
       grpc::StatusCode::INVALID_ARGUMENT},
      {"too many cells", [](auto& r) { r.mutable_grid()->set_rows(100000); },
       grpc::StatusCode::INVALID_ARGUMENT},
      {"unknown CRS", [](auto& r) { r.mutable_grid()->set_crs("EPSG:99999"); },
       grpc::StatusCode::INVALID_ARGUMENT},
      {"garbage CRS", [](auto& r) { r.mutable_grid()->set_crs("not a crs"); },
       grpc::StatusCode::INVALID_ARGUMENT},
      {"geographic CRS", [](auto& r) { r.mutable_grid()->set_crs("EPSG:4326"); },
       grpc::StatusCode::INVALID_ARGUMENT},
      {"entrance outside",
       [](auto& r) {
         r.mutable_entrance()->set_x(0);
         r.mutable_entrance()->set_y(0);
       },
       grpc::StatusCode::OUT_OF_RANGE},
      {"bad vehicle",
       [](auto& r) {
         auto* v = r.add_vehicles();
         v->set_name("x");
         v->set_object_class(v1::OBJECT_CLASS_DUMP_TRUCK);
         v->set_length_m(-1);
         v->set_width_m(2);
       },
       grpc::StatusCode::INVALID_ARGUMENT},
      {"vehicle class unset",
       [](auto& r) {
         auto* v = r.add_vehicles();
         v->set_name("x");
         v->set_length_m(5);
         v->set_width_m(2);
       },
       grpc::StatusCode::INVALID_ARGUMENT},
  };
  for (const auto& c : cases) {
    auto req = ValidRequest(std::string("other-") + c.what);
    c.mutate(req);
    auto st = Create(req, &out);
    EXPECT_EQ(st.error_code(), c.code) << c.what << ": " << st.error_message();
    EXPECT_FALSE(st.error_message().empty()) << c.what;
  }
  grpc::ClientContext ctx;
  v1::ListSitesResponse list;
  ASSERT_TRUE(stub_->ListSites(&ctx, {}, &list).ok());
  EXPECT_EQ(list.sites_size(), 1);  // no bad request stored anything
}

}  // namespace
}  // namespace digmap::server
