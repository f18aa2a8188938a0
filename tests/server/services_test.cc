// The query, semantic-map, relocalization, detection and surface services through a real
// gRPC channel to an in-process server on a SiteState over an in-memory store (flights made
// by the test processor): each is conversions plus a state or core call, so these check the
// conversions, the codes and the wiring.
#include <grpcpp/grpcpp.h>
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>

#include "core/common/surface_class.h"
#include "server/call_context.h"
#include "server/detection_service.h"
#include "server/query_service.h"
#include "server/reloc_service.h"
#include "server/semantic_map_service.h"
#include "server/surface_service.h"
#include "tests/server/test_sites.h"

namespace digmap::server {
namespace {

class ServicesTest : public ::testing::Test {
 protected:
  void SetUp() override {
    ASSERT_TRUE(sites_.models.Init(DIGMAP_DEFAULT_MODEL).ok());
    ASSERT_TRUE(sites_.surface_models.Init(DIGMAP_DEFAULT_SURFACE_MODEL).ok());
    site_ = sites_.AddSite("s");
    reloc_ = std::make_unique<RelocalizationService>(
        *sites_.state, std::move(*reloc::SessionManager::Create({})));
    grpc::ServerBuilder b;
    int port = 0;
    b.AddListeningPort("127.0.0.1:0", grpc::InsecureServerCredentials(), &port);
    for (grpc::Service* s : std::initializer_list<grpc::Service*>{
             &queries_, &maps_, reloc_.get(), &detections_, &surface_}) {
      b.RegisterService(s);
    }
    server_ = b.BuildAndStart();
    channel_ = grpc::CreateChannel("127.0.0.1:" + std::to_string(port),
                                   grpc::InsecureChannelCredentials());
  }
  void TearDown() override { server_->Shutdown(std::chrono::system_clock::now()); }

  std::int64_t AddFlight(const std::string& bytes, const std::string& time = "2026-04-01") {
    auto added = sites_.AddFlight(site_, bytes, time);
    EXPECT_TRUE(added.ok()) << added.status();
    return added.ok() ? added->flight.id : 0;
  }

  testing::TestSites sites_;
  std::int64_t site_ = 0;
  CallWatcher calls_{RealClock()};
  SiteQueries site_queries_{*sites_.state};
  QueryService queries_{site_queries_, calls_};
  SemanticMapService maps_{*sites_.state, calls_};
  std::unique_ptr<RelocalizationService> reloc_;
  DetectionService detections_{*sites_.state, calls_};
  SurfaceService surface_{*sites_.state, calls_};
  std::unique_ptr<grpc::Server> server_;
  std::shared_ptr<grpc::Channel> channel_;
};

TEST_F(ServicesTest, QueriesNeedAFlightThenPlan) {
  auto stub = v1::QueryService::NewStub(channel_);
  v1::SuggestParkingRequest park;
  park.set_site_id(site_);
  v1::SuggestParkingResponse parked;
  grpc::ClientContext c1;
  EXPECT_EQ(stub->SuggestParking(&c1, park, &parked).error_code(),
            grpc::StatusCode::FAILED_PRECONDITION);
  AddFlight(std::string(8000, '\0'));  // flat: elevation 0 on ground 0, no obstacle
  grpc::ClientContext c2;
  auto st = stub->SuggestParking(&c2, park, &parked);
  EXPECT_TRUE(st.ok()) << st.error_message();
  EXPECT_FALSE(parked.reason().empty());
  park.set_vehicle("spaceship");
  grpc::ClientContext c3;
  EXPECT_EQ(stub->SuggestParking(&c3, park, &parked).error_code(), grpc::StatusCode::NOT_FOUND);

  v1::PlanPathRequest path;
  path.set_site_id(site_);
  path.mutable_goal()->set_x(381018.0);
  path.mutable_goal()->set_y(3951012.0);
  path.set_compare_obstacle_only(true);
  v1::PlanPathResponse planned;
  grpc::ClientContext c4;
  st = stub->PlanPath(&c4, path, &planned);
  ASSERT_TRUE(st.ok()) << st.error_message();
  EXPECT_GT(planned.path().points_size(), 1);
  EXPECT_GT(planned.obstacle_only().points_size(), 1);
  path.mutable_goal()->set_x(0.0);
  grpc::ClientContext c5;
  EXPECT_EQ(stub->PlanPath(&c5, path, &planned).error_code(), grpc::StatusCode::OUT_OF_RANGE);
  path.set_semantic_weight(1e9);
  path.mutable_goal()->set_x(381018.0);
  grpc::ClientContext c6;
  EXPECT_EQ(stub->PlanPath(&c6, path, &planned).error_code(), grpc::StatusCode::INVALID_ARGUMENT);
}

TEST_F(ServicesTest, SemanticMapFieldsAtTheirScaleAndFusedAnew) {
  AddFlight(std::string(8000, '\x01'), "2026-04-01");
  AddFlight(std::string(6000, '\x02'), "2026-04-03");
  auto stub = v1::SemanticMapService::NewStub(channel_);
  v1::GetSemanticMapRequest req;
  req.set_site_id(site_);
  req.set_field_format(v1::GetSemanticMapRequest::FIELD_FORMAT_RASTER);
  req.set_max_field_pixels(64 * 96 / 4);
  req.add_classes(v1::OBJECT_CLASS_DUMP_TRUCK);
  v1::GetSemanticMapResponse resp;
  grpc::ClientContext c1;
  ASSERT_TRUE(stub->GetSemanticMap(&c1, req, &resp).ok());
  EXPECT_EQ(resp.days_used(), 2);
  ASSERT_EQ(resp.fields_size(), 1);
  EXPECT_EQ(resp.fields(0).scale(), 2);
  EXPECT_EQ(resp.fields(0).rows(), 32);
  EXPECT_EQ(resp.fields(0).values_u8().size(), 32u * 48u);
  req.mutable_options()->set_window_days(1);  // fused anew from the stored detections
  grpc::ClientContext c2;
  ASSERT_TRUE(stub->GetSemanticMap(&c2, req, &resp).ok());
  EXPECT_EQ(resp.days_used(), 1);
  req.mutable_options()->set_region_threshold(2.0);
  grpc::ClientContext c3;
  EXPECT_EQ(stub->GetSemanticMap(&c3, req, &resp).error_code(), grpc::StatusCode::INVALID_ARGUMENT);
}

TEST_F(ServicesTest, ImportedMapRelocalizes) {
  auto stub = v1::RelocalizationService::NewStub(channel_);
  v1::ImportSparseMapRequest imp;
  imp.set_site_id(site_);
  imp.set_map_file("pole, 381000, 3951004: 0, 8\ntoilet, 381000, 3950996: 8, 0\n");
  v1::SparseMap map;
  grpc::ClientContext c1;
  ASSERT_TRUE(stub->ImportSparseMap(&c1, imp, &map).ok());
  EXPECT_TRUE(map.imported());
  EXPECT_EQ(map.nodes_size(), 2);
  v1::StartRelocalizationRequest start;
  start.set_site_id(site_);
  v1::StartRelocalizationResponse session;
  grpc::ClientContext c2;
  ASSERT_TRUE(stub->StartRelocalization(&c2, start, &session).ok());
  v1::ObserveRequest obs;
  obs.set_session_id(session.session_id());
  obs.mutable_left()->set_category("pole");
  obs.mutable_left()->set_distance_m(4.0);
  obs.mutable_right()->set_category("toilet");
  obs.mutable_right()->set_distance_m(4.0);
  v1::ObserveResponse observed;
  grpc::ClientContext c3;
  ASSERT_TRUE(stub->Observe(&c3, obs, &observed).ok());
  EXPECT_GT(observed.candidates_size(), 0);
  imp.set_site_id(site_ + 100);
  grpc::ClientContext c4;
  EXPECT_EQ(stub->ImportSparseMap(&c4, imp, &map).error_code(), grpc::StatusCode::NOT_FOUND);
}

TEST_F(ServicesTest, DetectionsLabelsAndModelInfo) {
  const std::int64_t flight = AddFlight(std::string(5000, '\x03'));
  auto stub = v1::DetectionService::NewStub(channel_);
  v1::ListDetectionsRequest list;
  list.set_flight_id(flight);
  v1::ListDetectionsResponse dets;
  grpc::ClientContext c1;
  ASSERT_TRUE(stub->ListDetections(&c1, list, &dets).ok());
  ASSERT_EQ(dets.detections_size(), 5);
  list.set_min_confidence(2.0f);  // no detection is that sure
  grpc::ClientContext c2;
  ASSERT_TRUE(stub->ListDetections(&c2, list, &dets).ok());
  EXPECT_EQ(dets.detections_size(), 0);
  v1::LabelDetectionsRequest label;
  label.set_flight_id(flight);
  auto* l = label.add_labels();
  l->set_detection_id(1);
  l->set_object_class(v1::OBJECT_CLASS_NOISE);
  v1::LabelDetectionsResponse labelled;
  grpc::ClientContext c3;
  ASSERT_TRUE(stub->LabelDetections(&c3, label, &labelled).ok());
  list.set_min_confidence(0.0f);
  grpc::ClientContext c4;
  ASSERT_TRUE(stub->ListDetections(&c4, list, &dets).ok());
  EXPECT_EQ(dets.detections(0).label(), v1::OBJECT_CLASS_NOISE);
  v1::GetModelInfoRequest info_req;
  info_req.set_site_id(site_);
  v1::ModelInfo info;
  grpc::ClientContext c5;
  ASSERT_TRUE(stub->GetModelInfo(&c5, info_req, &info).ok());
  EXPECT_EQ(info.site_id(), 0);  // the default model
  v1::TrainClassifierRequest train;
  train.set_site_id(site_);
  grpc::ClientContext c6;
  EXPECT_EQ(stub->TrainClassifier(&c6, train, &info).error_code(),
            grpc::StatusCode::FAILED_PRECONDITION);
}

// LabelArea: the cells inside standing > 0.5 m above the ground form the object, detections
// with more than half of their cells in it are named, the label is stored; bad polygons,
// classes, flights and areas without an object get their codes and store nothing.
TEST_F(ServicesTest, AreaLabelsAreValidatedAndStored) {
  // Elevation 3 m on ground 0; detections 1..5 are the cells (1, 0) .. (1, 4).
  const std::int64_t flight = AddFlight(std::string(5000, '\x03'));
  const std::int64_t flat = AddFlight(std::string(4000, '\0'), "2026-04-02");
  auto stub = v1::DetectionService::NewStub(channel_);
  auto request = [&](std::int64_t f, std::vector<std::pair<double, double>> vertices) {
    v1::LabelAreaRequest r;
    r.set_flight_id(f);
    r.set_object_class(v1::OBJECT_CLASS_DUMP_TRUCK);
    for (auto [x, y] : vertices) {
      auto* v = r.mutable_area()->add_vertices();
      v->set_x(x);
      v->set_y(y);
    }
    return r;
  };
  auto call = [&](const v1::LabelAreaRequest& r, v1::AreaLabel* out) {
    grpc::ClientContext ctx;
    return stub->LabelArea(&ctx, r, out).error_code();
  };
  // Cells of rows 0-2, cols 0-2 (the north-west corner): 9 cells, detections 1-3 in it.
  const std::vector<std::pair<double, double>> corner = {
      {381000.0, 3951015.25}, {381000.75, 3951015.25}, {381000.75, 3951016.0},
      {381000.0, 3951016.0}};
  v1::AreaLabel stored;
  ASSERT_EQ(call(request(flight, corner), &stored), grpc::StatusCode::OK);
  EXPECT_GT(stored.id(), 0);
  EXPECT_EQ(stored.flight_id(), flight);
  EXPECT_EQ(stored.object_class(), v1::OBJECT_CLASS_DUMP_TRUCK);
  EXPECT_EQ(stored.num_cells(), 9);
  EXPECT_THAT(stored.replaced_detection_ids(), ::testing::ElementsAre(1, 2, 3));
  v1::LabelAreaRequest box;
  box.set_flight_id(flight);
  box.set_object_class(v1::OBJECT_CLASS_NOISE);
  box.mutable_box()->mutable_center()->set_x(381001.375);
  box.mutable_box()->mutable_center()->set_y(3951015.625);
  box.mutable_box()->set_length(0.75);
  box.mutable_box()->set_width(0.75);
  v1::AreaLabel boxed;
  ASSERT_EQ(call(box, &boxed), grpc::StatusCode::OK);
  EXPECT_EQ(boxed.num_cells(), 9);  // cols 4-6
  EXPECT_THAT(boxed.replaced_detection_ids(), ::testing::ElementsAre(5));
  EXPECT_EQ(boxed.area().vertices_size(), 4);
  const auto labels = sites_.store->GetAreaLabels(flight).value();
  ASSERT_EQ(labels.size(), 2u);
  EXPECT_EQ(labels[0].object_class, ObjectClass::kDumpTruck);
  EXPECT_EQ(labels[1].object_class, ObjectClass::kNoise);

  const auto invalid = grpc::StatusCode::INVALID_ARGUMENT;
  v1::AreaLabel ignored;
  EXPECT_EQ(call(request(flight, {{381000.0, 3951015.0}, {381001.0, 3951016.0},
                                  {381001.0, 3951015.0}, {381000.0, 3951016.0}}),
                 &ignored),
            invalid) << "a bow tie";
  EXPECT_EQ(call(request(flight, {{381000.0, 3951015.0}, {std::nan(""), 3951016.0},
                                  {381001.0, 3951015.0}}),
                 &ignored),
            invalid);
  EXPECT_EQ(call(request(flight, {{381000.0, 3951015.0}, {381001.0, 3951015.5},
                                  {381002.0, 3951016.0}}),
                 &ignored),
            invalid) << "collinear";
  EXPECT_EQ(call(request(flight, {{380990.0, 3951015.0}, {381001.0, 3951015.0},
                                  {381001.0, 3951016.0}}),
                 &ignored),
            invalid) << "outside the site";
  std::vector<std::pair<double, double>> many;
  for (int i = 0; i < 300; ++i) {
    const double a = 2 * 3.141592653589793 * i / 300;
    many.push_back({381012.0 + 4 * std::cos(a), 3951008.0 + 4 * std::sin(a)});
  }
  EXPECT_EQ(call(request(flight, many), &ignored), invalid) << "over 256 vertices";
  EXPECT_EQ(call(request(flat, corner), &ignored), invalid) << "nothing stands in it";
  v1::LabelAreaRequest unset = request(flight, corner);
  unset.set_object_class(v1::OBJECT_CLASS_UNSPECIFIED);
  EXPECT_EQ(call(unset, &ignored), invalid);
  v1::LabelAreaRequest empty;
  empty.set_flight_id(flight);
  empty.set_object_class(v1::OBJECT_CLASS_NOISE);
  EXPECT_EQ(call(empty, &ignored), invalid) << "no polygon, no box";
  box.mutable_box()->set_width(0.0);
  EXPECT_EQ(call(box, &ignored), invalid) << "a box of no width";
  EXPECT_EQ(call(request(flight + 100, corner), &ignored), grpc::StatusCode::NOT_FOUND);
  EXPECT_EQ(sites_.store->GetAreaLabels(flight)->size(), 2u) << "refused labels store nothing";
  EXPECT_TRUE(sites_.store->GetAreaLabels(flat)->empty());
}

// RankForLabelling's wiring: a flight's or the site's unlabelled detections, the limit, the
// codes (the ranking itself: LabellingTest in tests/core/pipeline).
TEST_F(ServicesTest, RankForLabellingListsUnlabelledDetections) {
  const std::int64_t first = AddFlight(std::string(5000, '\x03'));
  const std::int64_t second = AddFlight(std::string(3000, '\x04'), "2026-04-02");
  ASSERT_TRUE(sites_.state->LabelDetections(first, {{1, ObjectClass::kNoise}}).ok());
  auto stub = v1::DetectionService::NewStub(channel_);
  auto rank = [&](std::int64_t flight, std::int64_t site, int limit,
                  v1::RankForLabellingResponse* out) {
    v1::RankForLabellingRequest r;
    r.set_flight_id(flight);
    r.set_site_id(site);
    r.set_limit(limit);
    grpc::ClientContext ctx;
    return stub->RankForLabelling(&ctx, r, out).error_code();
  };
  v1::RankForLabellingResponse resp;
  ASSERT_EQ(rank(first, 0, 0, &resp), grpc::StatusCode::OK);
  EXPECT_EQ(resp.unlabelled(), 4);  // 5 detections, 1 labelled
  ASSERT_EQ(resp.candidates_size(), 4);
  for (const auto& c : resp.candidates()) {
    EXPECT_EQ(c.flight_id(), first);
    EXPECT_NE(c.detection_id(), 1);
    EXPECT_EQ(c.num_cells(), 1);
  }
  double gain = 0;
  for (const auto& c : resp.candidates()) gain += c.expected_gain();
  EXPECT_DOUBLE_EQ(resp.expected_gain(), gain);
  v1::RankForLabellingResponse site;
  ASSERT_EQ(rank(0, site_, 2, &site), grpc::StatusCode::OK);
  EXPECT_EQ(site.unlabelled(), 4 + 3);
  EXPECT_EQ(site.candidates_size(), 2);
  const auto invalid = grpc::StatusCode::INVALID_ARGUMENT;
  EXPECT_EQ(rank(first, 0, -1, &resp), invalid);
  EXPECT_EQ(rank(first, 0, 1001, &resp), invalid);
  EXPECT_EQ(rank(0, 0, 0, &resp), invalid);
  EXPECT_EQ(rank(second + 100, 0, 0, &resp), grpc::StatusCode::NOT_FOUND);
  EXPECT_EQ(rank(0, site_ + 100, 0, &resp), grpc::StatusCode::NOT_FOUND);
}

TEST_F(ServicesTest, SurfaceLabelsNeedAnOrthophoto) {
  const std::int64_t flight = AddFlight(std::string(3000, '\x04'));
  auto stub = v1::SurfaceService::NewStub(channel_);
  v1::LabelSurfaceRequest req;
  req.set_flight_id(flight);
  auto* region = req.add_regions();
  region->set_surface_class("road");
  for (const auto& [x, y] : std::vector<std::pair<double, double>>{
           {381001, 3951001}, {381005, 3951001}, {381005, 3951005}}) {
    auto* v = region->mutable_polygon()->add_vertices();
    v->set_x(x);
    v->set_y(y);
  }
  v1::LabelSurfaceResponse resp;
  grpc::ClientContext c1;
  EXPECT_EQ(stub->LabelSurface(&c1, req, &resp).error_code(), grpc::StatusCode::FAILED_PRECONDITION);
  region->set_surface_class("lava");
  grpc::ClientContext c2;
  EXPECT_EQ(stub->LabelSurface(&c2, req, &resp).error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  req.set_flight_id(flight + 1000);
  grpc::ClientContext c3;
  EXPECT_EQ(stub->LabelSurface(&c3, req, &resp).error_code(), grpc::StatusCode::NOT_FOUND);
  v1::GetSurfaceModelInfoRequest info_req;
  info_req.set_site_id(site_);
  v1::SurfaceModelInfo info;
  grpc::ClientContext c4;
  ASSERT_TRUE(stub->GetSurfaceModelInfo(&c4, info_req, &info).ok());
  EXPECT_FALSE(info.site_model());
  EXPECT_EQ(info.class_names_size(), kNumSurfaceClasses);
}

}  // namespace
}  // namespace digmap::server
