// SiteState on an in-memory store: the add-flight transaction, per-site serialization with
// deletes, cancellation, degraded sites, ids and caches.
#include "server/site_state.h"

#include <gtest/gtest.h>

#include <thread>

#include "core/pipeline/perception.h"
#include "tests/server/test_sites.h"

namespace digmap::server {
namespace {

using testing::ForwardingStore;
using testing::TestSites;

TEST(SiteStateTest, CreateListGetDeleteNeverReusesIds) {
  TestSites t;
  const std::int64_t a = t.AddSite("a");
  const std::int64_t b = t.AddSite("b");
  EXPECT_GT(b, a);
  EXPECT_EQ(t.state->List().size(), 2u);
  ASSERT_TRUE(t.state->Get(a).ok());
  EXPECT_EQ(t.state->CreateSite(testing::SmallSite("a")).status().code(),
            absl::StatusCode::kAlreadyExists);
  ASSERT_TRUE(t.state->DeleteSite(b).ok());
  EXPECT_EQ(t.state->Get(b).status().code(), absl::StatusCode::kNotFound);
  EXPECT_EQ(t.state->DeleteSite(b).code(), absl::StatusCode::kNotFound);
  const std::int64_t c = t.AddSite("c");
  EXPECT_GT(c, b) << "the id of a deleted site is never handed out again";
  SiteRecord huge = testing::SmallSite("huge");
  huge.grid.rows = 1 << 14;
  huge.grid.cols = 1 << 14;
  EXPECT_EQ(t.state->CreateSite(huge).status().code(), absl::StatusCode::kInvalidArgument);
}

TEST(SiteStateTest, AddFlightPublishesAfterTheCommitAndSurvivesAReopen) {
  TestSites t;
  const std::int64_t site = t.AddSite("s");
  auto added = t.AddFlight(site, std::string(5500, 'x'));
  ASSERT_TRUE(added.ok()) << added.status();
  EXPECT_FALSE(added->duplicate);
  EXPECT_GT(added->flight.id, 0);
  EXPECT_EQ(added->flight.num_detections, 5);
  auto snap = *t.state->Get(site);
  ASSERT_EQ(snap->flights.size(), 1u);
  ASSERT_NE(snap->latest, nullptr);
  EXPECT_EQ(snap->latest->flight_id, added->flight.id);  // known before the commit, never patched
  ASSERT_NE(snap->semantic, nullptr);
  EXPECT_EQ(snap->semantic->num_days, 1);
  EXPECT_EQ(snap, added->snapshot);

  auto again = t.AddFlight(site, std::string(5500, 'x'));
  ASSERT_TRUE(again.ok());
  EXPECT_TRUE(again->duplicate);
  EXPECT_EQ(again->flight.id, added->flight.id);

  t.Open();  // a restart rebuilds the same model from the store
  auto reopened = *t.state->Get(site);
  EXPECT_EQ(reopened->flights.size(), 1u);
  ASSERT_NE(reopened->latest, nullptr);
  EXPECT_EQ(reopened->latest->flight_id, added->flight.id);
  EXPECT_EQ(reopened->semantic->num_days, 1);
}

// Fusion day ids are the flight ids, before and after a restart: deleting one of two
// flights takes exactly its day out.
TEST(SiteStateTest, DeleteOneOfTwoFusedFlights) {
  TestSites t;
  const std::int64_t site = t.AddSite("s");
  auto first = *t.AddFlight(site, std::string(3000, 'a'), "2026-04-01");
  auto second = *t.AddFlight(site, std::string(4000, 'b'), "2026-04-02");
  EXPECT_EQ((*t.state->Get(site))->semantic->num_days, 2);
  ASSERT_TRUE(t.state->DeleteFlight(first.flight.id).ok());
  auto snap = *t.state->Get(site);
  EXPECT_EQ(snap->semantic->num_days, 1);
  EXPECT_EQ(snap->latest->flight_id, second.flight.id);
  EXPECT_EQ(t.state->DeleteFlight(first.flight.id).code(), absl::StatusCode::kNotFound);
  ASSERT_TRUE(t.state->DeleteFlight(second.flight.id).ok());
  snap = *t.state->Get(site);
  EXPECT_TRUE(snap->flights.empty());
  EXPECT_EQ(snap->latest, nullptr);
  EXPECT_EQ(snap->semantic, nullptr);
}

// The crash of issue 14: a delete while an upload of the site runs. The delete takes the
// site's lock, so it waits for the upload; an upload that reaches the lock after the delete
// answers NOT_FOUND, never ALREADY_EXISTS; nothing of the site is left.
TEST(SiteStateTest, DeleteSiteDuringAnUploadWaitsForIt) {
  TestSites t;
  const std::int64_t site = t.AddSite("s");
  t.processor.Hold();
  absl::StatusOr<AddedFlight> first = absl::UnknownError("not run");
  std::thread upload([&] { first = t.AddFlight(site, std::string(3000, 'u')); });
  ASSERT_TRUE(t.processor.WaitEntered(1));
  absl::StatusOr<AddedFlight> queued = absl::UnknownError("not run");
  std::thread second([&] { queued = t.AddFlight(site, std::string(2000, 'v')); });
  std::atomic<bool> deleted{false};
  absl::Status delete_status;
  std::thread del([&] {
    delete_status = t.state->DeleteSite(site);
    deleted = true;
  });
  std::this_thread::sleep_for(std::chrono::milliseconds(200));
  EXPECT_FALSE(deleted) << "the delete must wait for the running upload";
  t.processor.Release();
  upload.join();
  second.join();
  del.join();
  EXPECT_TRUE(delete_status.ok()) << delete_status;
  EXPECT_TRUE(first.ok()) << first.status();  // acknowledged before the delete
  EXPECT_TRUE(queued.ok() || absl::IsNotFound(queued.status())) << queued.status();
  EXPECT_EQ(t.state->Get(site).status().code(), absl::StatusCode::kNotFound);
  EXPECT_TRUE(t.store->ListFlights(site)->empty());
  EXPECT_EQ(t.AddFlight(site, std::string(1000, 'w')).status().code(),
            absl::StatusCode::kNotFound);
}

TEST(SiteStateTest, CancelledUploadStopsAndStoresNothing) {
  TestSites t;
  const std::int64_t site = t.AddSite("s");
  t.processor.Hold();
  CancelToken cancel;
  absl::StatusOr<AddedFlight> result = absl::UnknownError("not run");
  std::thread upload([&] { result = t.AddFlight(site, std::string(3000, 'c'), "2026-04-01", cancel); });
  ASSERT_TRUE(t.processor.WaitEntered(1));
  const auto t0 = std::chrono::steady_clock::now();
  cancel.Cancel();
  upload.join();
  EXPECT_LT(std::chrono::steady_clock::now() - t0, std::chrono::seconds(1));
  EXPECT_EQ(result.status().code(), absl::StatusCode::kCancelled) << result.status();
  t.processor.Release();
  EXPECT_TRUE((*t.state->Get(site))->flights.empty());
  EXPECT_TRUE(t.store->ListFlights(site)->empty());
}

// A store whose next CommitFlight fails.
class FailingCommitStore final : public ForwardingStore {
 public:
  using ForwardingStore::ForwardingStore;
  absl::StatusOr<FlightRecord> CommitFlight(const FlightData& flight) override {
    if (fail_next_.exchange(false)) return absl::UnavailableError("disk full");
    return ForwardingStore::CommitFlight(flight);
  }
  std::atomic<bool> fail_next_{false};
};

TEST(SiteStateTest, FailedCommitTakesTheDayOutAgain) {
  auto store = std::make_unique<FailingCommitStore>(OpenSqliteStore(":memory:").value());
  FailingCommitStore* failing = store.get();
  TestSites t(std::move(store));
  const std::int64_t site = t.AddSite("s");
  failing->fail_next_ = true;
  EXPECT_EQ(t.AddFlight(site, std::string(3000, 'f')).status().code(),
            absl::StatusCode::kUnavailable);
  auto snap = *t.state->Get(site);
  EXPECT_TRUE(snap->flights.empty());
  EXPECT_EQ(snap->semantic, nullptr);
  ASSERT_TRUE(t.AddFlight(site, std::string(3000, 'g')).ok());
  EXPECT_EQ((*t.state->Get(site))->semantic->num_days, 1) << "the failed day was taken out";
}

// A store whose stored data of some sites cannot be read.
class CorruptStore final : public ForwardingStore {
 public:
  using ForwardingStore::ForwardingStore;
  absl::StatusOr<std::vector<SiteRecord>> ListSites() override {
    auto sites = ForwardingStore::ListSites();
    if (sites.ok()) {
      for (auto& s : *sites) {
        if (s.id == zero_rows_site) s.grid.rows = 0;
      }
    }
    return sites;
  }
  absl::StatusOr<std::vector<Detection>> LoadDetections(std::int64_t id) override {
    if (id == corrupt_flight) {
      return absl::DataLossError(absl::StrCat("flight ", id, ": detection 1: corrupt blobs"));
    }
    return ForwardingStore::LoadDetections(id);
  }
  std::int64_t corrupt_flight = -1;
  std::int64_t zero_rows_site = -1;
};

TEST(SiteStateTest, CorruptSitesAreServedDegradedTheOthersNormally) {
  auto store = std::make_unique<CorruptStore>(OpenSqliteStore(":memory:").value());
  CorruptStore* corrupt = store.get();
  TestSites t(std::move(store));
  const std::int64_t bad = t.AddSite("bad");
  const std::int64_t zero = t.AddSite("zero");
  const std::int64_t good = t.AddSite("good");
  const auto bad_flight = *t.AddFlight(bad, std::string(3000, 'b'));
  ASSERT_TRUE(t.AddFlight(bad, std::string(2000, 'c'), "2026-04-02").ok());
  ASSERT_TRUE(t.AddFlight(good, std::string(3000, 'g')).ok());
  corrupt->corrupt_flight = bad_flight.flight.id;
  corrupt->zero_rows_site = zero;
  t.Open();  // a restart meets the corruption

  auto got = t.state->Get(bad);
  ASSERT_EQ(got.status().code(), absl::StatusCode::kDataLoss);
  EXPECT_NE(got.status().message().find(absl::StrCat("site ", bad)), std::string_view::npos)
      << got.status();
  EXPECT_NE(got.status().message().find(absl::StrCat("flight ", bad_flight.flight.id)),
            std::string_view::npos)
      << got.status();
  auto z = t.state->Get(zero);
  EXPECT_EQ(z.status().code(), absl::StatusCode::kDataLoss);
  EXPECT_NE(z.status().message().find(absl::StrCat("site ", zero)), std::string_view::npos)
      << z.status();
  // The others serve; every call of a degraded site says why.
  ASSERT_TRUE(t.state->Get(good).ok());
  EXPECT_TRUE(t.AddFlight(good, std::string(4000, 'h'), "2026-04-03").ok());
  EXPECT_EQ(t.AddFlight(bad, std::string(4000, 'i')).status().code(), absl::StatusCode::kDataLoss);
  EXPECT_EQ(t.state->GetFlight(bad_flight.flight.id).status().code(),
            absl::StatusCode::kDataLoss);
  EXPECT_EQ(t.state->ImportSparseMap(bad, "pole, 0, 0: 0\n").status().code(),
            absl::StatusCode::kDataLoss);
  const auto listed = t.state->List();
  ASSERT_EQ(listed.size(), 3u);
  EXPECT_EQ(listed[0].status.code(), absl::StatusCode::kDataLoss);
  EXPECT_TRUE(listed[2].status.ok());
  // Deleting the flight named makes the site serve again.
  corrupt->corrupt_flight = -1;
  ASSERT_TRUE(t.state->DeleteFlight(bad_flight.flight.id).ok());
  auto healed = t.state->Get(bad);
  ASSERT_TRUE(healed.ok()) << healed.status();
  EXPECT_EQ((*healed)->flights.size(), 1u);
  // A degraded site can be deleted.
  EXPECT_TRUE(t.state->DeleteSite(zero).ok());
}

TEST(SiteStateTest, ImportSparseMapPublishesAndPersists) {
  TestSites t;
  const std::int64_t site = t.AddSite("s");
  EXPECT_EQ(t.state->ImportSparseMap(site, "pole, 1, 2: 0, 5\nbad line\n").status().code(),
            absl::StatusCode::kInvalidArgument);
  auto snap = t.state->ImportSparseMap(site, "pole, 381001, 3951001: 0\n");
  ASSERT_TRUE(snap.ok()) << snap.status();
  EXPECT_TRUE((*snap)->sparse_map_imported);
  ASSERT_NE((*snap)->sparse_map, nullptr);
  EXPECT_EQ((*snap)->sparse_map->nodes().size(), 1u);
  t.Open();
  EXPECT_TRUE((*t.state->Get(site))->sparse_map_imported);
}

#ifdef DIGMAP_DEFAULT_MODEL
// The classifier-cache bug of issue 14: a new site must not inherit a deleted site's model.
TEST(SiteStateTest, DeletingASiteClearsItsCachedClassifier) {
  TestSites t;
  ASSERT_TRUE(t.models.Init(DIGMAP_DEFAULT_MODEL).ok());
  auto model = pipeline::PerceptionModel::LoadFile(DIGMAP_DEFAULT_MODEL);
  ASSERT_TRUE(model.ok()) << model.status();
  const std::int64_t old_site = t.AddSite("old");
  ASSERT_TRUE(t.models.SetSiteModel(old_site, *model, "the old site's model").ok());
  EXPECT_EQ(t.state->Classifier(old_site)->record.site_id, old_site);
  ASSERT_TRUE(t.state->DeleteSite(old_site).ok());
  EXPECT_EQ(t.models.Get(old_site)->record.site_id, 0) << "the cache still holds its model";
  const std::int64_t new_site = t.AddSite("new");
  EXPECT_NE(new_site, old_site);
  auto active = t.state->Classifier(new_site);
  ASSERT_TRUE(active.ok()) << active.status();
  EXPECT_EQ(active->record.site_id, 0) << active->record.description;
}
#endif

TEST(IngestQueueTest, RunsJobsAndAnswersAfterStop) {
  IngestQueue queue(2);
  auto a = queue.Submit([] { return absl::OkStatus(); });
  auto b = queue.Submit([] { return absl::InternalError("b"); });
  EXPECT_TRUE(a.get().ok());
  EXPECT_EQ(b.get().code(), absl::StatusCode::kInternal);
  queue.Stop();
  EXPECT_EQ(queue.Submit([] { return absl::OkStatus(); }).get().code(),
            absl::StatusCode::kUnavailable);
}

// A job that holds the queue's worker until `release`; returns once it is running.
std::future<absl::Status> SubmitHeldJob(IngestQueue& queue, std::atomic<bool>& release) {
  auto started = std::make_shared<std::atomic<bool>>(false);
  auto running = queue.Submit([started, &release] {
    *started = true;
    while (!release) std::this_thread::sleep_for(std::chrono::milliseconds(1));
    return absl::OkStatus();
  });
  while (!*started) std::this_thread::sleep_for(std::chrono::milliseconds(1));
  return running;
}

TEST(IngestQueueTest, QueuedJobsAreCancelledAtStop) {
  IngestQueue queue(1);
  std::atomic<bool> release{false};
  auto running = SubmitHeldJob(queue, release);
  auto queued = queue.Submit([] { return absl::OkStatus(); });
  std::thread stop([&] { queue.Stop(); });
  std::this_thread::sleep_for(std::chrono::milliseconds(50));
  release = true;
  stop.join();
  EXPECT_TRUE(running.get().ok());
  EXPECT_EQ(queued.get().code(), absl::StatusCode::kCancelled);
}

// A full queue refuses at once (RESOURCE_EXHAUSTED) instead of holding more uploads' bytes.
TEST(IngestQueueTest, AFullQueueAnswersResourceExhausted) {
  IngestQueue queue(1, /*max_queued=*/2);
  std::atomic<bool> release{false};
  auto running = SubmitHeldJob(queue, release);
  EXPECT_EQ(queue.running(), 1);
  auto q1 = queue.Submit([] { return absl::OkStatus(); });
  auto q2 = queue.Submit([] { return absl::OkStatus(); });
  EXPECT_EQ(queue.queued(), 2u);
  auto refused = queue.Submit([] { return absl::OkStatus(); });
  ASSERT_EQ(refused.wait_for(std::chrono::seconds(0)), std::future_status::ready);
  const absl::Status st = refused.get();
  EXPECT_EQ(st.code(), absl::StatusCode::kResourceExhausted);
  EXPECT_NE(st.message().find("2 uploads waiting"), absl::string_view::npos) << st;
  release = true;
  EXPECT_TRUE(running.get().ok());
  EXPECT_TRUE(q1.get().ok());
  EXPECT_TRUE(q2.get().ok());
  EXPECT_TRUE(queue.Submit([] { return absl::OkStatus(); }).get().ok());  // room again
}

// --- Re-classification of the stored flights after the active model changed ---

// What the stored detections of `flight_id` are when classified by `model` (the job's
// computation done here, from the store).
// The classes the re-classification gives an unlabelled stored flight: detected again on its
// stored layers and ground by `model` (pipeline::RedetectFlight).
std::vector<ObjectClass> ExpectedClasses(Store& store, std::int64_t flight_id,
                                         const pipeline::PerceptionModel& model) {
  auto layers = store.LoadLayers(flight_id);
  EXPECT_TRUE(layers.ok()) << layers.status();
  if (!layers.ok()) return {};
  pipeline::PerceptionWorkspace ws;
  pipeline::SegmentedFlight segmented;
  auto detections = pipeline::RedetectFlight(*layers, layers->at(layers::kGround), model, {}, ws,
                                             segmented);
  EXPECT_TRUE(detections.ok()) << detections.status();
  std::vector<ObjectClass> out;
  if (!detections.ok()) return out;
  for (const Detection& d : *detections) out.push_back(d.object_class);
  return out;
}

std::vector<ObjectClass> StoredClasses(Store& store, std::int64_t flight_id) {
  std::vector<ObjectClass> out;
  const auto detections = store.LoadDetections(flight_id);
  EXPECT_TRUE(detections.ok()) << detections.status();
  if (!detections.ok()) return out;
  for (const Detection& d : *detections) out.push_back(d.object_class);
  return out;
}

// TestSites on a fault-injecting store `S` over an in-memory one (`store` points to it), with
// the default model loaded: the re-classification needs a real model.
template <typename S>
std::unique_ptr<TestSites> SitesOn(S*& store) {
  auto owned = std::make_unique<S>(OpenSqliteStore(":memory:").value());
  store = owned.get();
  auto sites = std::make_unique<TestSites>(std::move(owned));
  EXPECT_TRUE(sites->models.Init(DIGMAP_DEFAULT_MODEL).ok());
  return sites;
}

// A store whose detection-class writes fail from the `fail_from`-th on (0-based; -1 never):
// a disk gone, or a crash, mid-way through a re-classification.
class FailingClassWrites final : public ForwardingStore {
 public:
  using ForwardingStore::ForwardingStore;
  absl::Status UpdateDetectionClasses(std::int64_t flight,
                                      const std::vector<Detection>& detections) override {
    if (fail_from >= 0 && calls++ >= fail_from) return absl::UnavailableError("disk gone");
    return ForwardingStore::UpdateDetectionClasses(flight, detections);
  }
  absl::Status ReplaceDetections(std::int64_t flight,
                                 const std::vector<Detection>& detections) override {
    if (fail_from >= 0 && calls++ >= fail_from) return absl::UnavailableError("disk gone");
    return ForwardingStore::ReplaceDetections(flight, detections);
  }
  std::atomic<int> fail_from{-1};
  std::atomic<int> calls{0};
};

// Activating a model re-classifies every stored flight in the background; interrupted after
// the first flight (its write failed), each flight is all old or all new, the store's
// marker stays, and the next start (a restart) finishes the job.
TEST(SiteStateTest, AnInterruptedReclassificationIsResumedByTheNextStart) {
  FailingClassWrites* store = nullptr;
  const auto sites = SitesOn(store);
  TestSites& t = *sites;
  const std::int64_t site = t.AddSite("s");
  std::vector<std::int64_t> flights;
  for (int k = 0; k < 3; ++k) {
    auto added = t.AddFlight(site, std::string(3000 + 1000 * k, static_cast<char>('a' + 3 * k)),
                             "2026-04-0" + std::to_string(k + 1));
    ASSERT_TRUE(added.ok()) << added.status();
    flights.push_back(added->flight.id);
  }
  const auto model = t.models.Get(site).value();
  std::vector<std::vector<ObjectClass>> before, expected;
  for (std::int64_t f : flights) {
    before.push_back(StoredClasses(*t.store, f));
    expected.push_back(ExpectedClasses(*t.store, f, *model.model));
  }
  ASSERT_NE(before, expected) << "the model must change some class, or nothing is tested";

  store->fail_from = 1;
  ASSERT_TRUE(t.state->ActivateModel(site, model.record.id).ok());
  auto job = t.state->WaitForReclassification(site, std::chrono::seconds(60));
  ASSERT_TRUE(job.ok()) << job.status();
  EXPECT_EQ(job->state, ReclassificationState::kFailed);
  EXPECT_TRUE(absl::IsUnavailable(job->error)) << job->error;
  EXPECT_EQ(job->flights_done, 1);
  EXPECT_EQ(job->flights_total, 3);
  EXPECT_EQ(t.store->PendingReclassification(site).value(), model.record.id);
  int renewed = 0;
  for (std::size_t k = 0; k < flights.size(); ++k) {
    const auto now = StoredClasses(*t.store, flights[k]);
    EXPECT_TRUE(now == before[k] || now == expected[k]) << "flight " << flights[k] << " is mixed";
    renewed += now == expected[k] && now != before[k];
  }
  EXPECT_EQ(renewed, before[0] != expected[0] ? 1 : 0);

  store->fail_from = -1;
  t.Open();  // the restart
  job = t.state->WaitForReclassification(site, std::chrono::seconds(60));
  ASSERT_TRUE(job.ok()) << job.status();
  EXPECT_EQ(job->state, ReclassificationState::kDone) << job->error;
  EXPECT_EQ(job->model_id, model.record.id);
  EXPECT_EQ(job->flights_done, 3);
  for (std::size_t k = 0; k < flights.size(); ++k) {
    EXPECT_EQ(StoredClasses(*t.store, flights[k]), expected[k]) << "flight " << flights[k];
  }
  EXPECT_EQ(t.store->PendingReclassification(site).value(), 0);
  // The published snapshot shows them: the latest flight's detections are the new ones.
  auto snap = t.state->Get(site).value();
  ASSERT_NE(snap->latest, nullptr);
  std::vector<ObjectClass> latest;
  for (const Detection& d : snap->latest->detections) latest.push_back(d.object_class);
  EXPECT_EQ(latest, expected.back());
}

// Holds the re-classifier's first read of detections until released (deletes run meanwhile).
class HeldDetectionReads final : public ForwardingStore {
 public:
  using ForwardingStore::ForwardingStore;
  absl::StatusOr<std::vector<Detection>> LoadDetections(std::int64_t flight) override {
    {
      std::unique_lock lock(mu_);
      if (hold_ && !entered_) {  // only the first reader: the re-classifier
        entered_ = true;
        cv_.notify_all();
        cv_.wait(lock, [&] { return !hold_; });
      }
    }
    return ForwardingStore::LoadDetections(flight);
  }
  void Hold() {
    std::lock_guard lock(mu_);
    hold_ = true;
    entered_ = false;
  }
  bool WaitEntered() {
    std::unique_lock lock(mu_);
    return cv_.wait_for(lock, std::chrono::seconds(10), [&] { return entered_; });
  }
  void Release() {
    std::lock_guard lock(mu_);
    hold_ = false;
    cv_.notify_all();
  }

 private:
  std::mutex mu_;
  std::condition_variable cv_;
  bool hold_ = false;
  bool entered_ = false;
};

// A flight deleted during the job is skipped and stays deleted; a site deleted during the
// job stops it, and nothing of the site comes back.
TEST(SiteStateTest, DeletesDuringAReclassificationResurrectNothing) {
  HeldDetectionReads* store = nullptr;
  const auto sites = SitesOn(store);
  TestSites& t = *sites;
  const std::int64_t site = t.AddSite("s");
  const std::int64_t first = t.AddFlight(site, std::string(3000, 'a'), "2026-04-01")->flight.id;
  const std::int64_t second = t.AddFlight(site, std::string(4000, 'g'), "2026-04-02")->flight.id;
  const auto model = t.models.Get(site).value();

  store->Hold();
  ASSERT_TRUE(t.state->ActivateModel(site, model.record.id).ok());
  ASSERT_TRUE(store->WaitEntered());
  ASSERT_TRUE(t.state->DeleteFlight(first).ok());
  store->Release();
  auto job = t.state->WaitForReclassification(site, std::chrono::seconds(60));
  ASSERT_TRUE(job.ok()) << job.status();
  EXPECT_EQ(job->state, ReclassificationState::kDone) << job->error;
  EXPECT_EQ(t.store->GetFlight(first).status().code(), absl::StatusCode::kNotFound);
  EXPECT_EQ(t.store->LoadDetections(first).status().code(), absl::StatusCode::kNotFound);
  auto snap = t.state->Get(site).value();
  ASSERT_EQ(snap->flights.size(), 1u);
  EXPECT_EQ(snap->flights[0].id, second);
  EXPECT_EQ(StoredClasses(*t.store, second), ExpectedClasses(*t.store, second, *model.model));

  store->Hold();
  ASSERT_TRUE(t.state->ActivateModel(site, model.record.id).ok());
  ASSERT_TRUE(store->WaitEntered());
  ASSERT_TRUE(t.state->DeleteSite(site).ok());
  store->Release();
  EXPECT_EQ(t.state->WaitForReclassification(site, std::chrono::seconds(5)).status().code(),
            absl::StatusCode::kNotFound);
  // The job stops at its next step; whatever it still does finds no rows to write.
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  EXPECT_EQ(t.state->Get(site).status().code(), absl::StatusCode::kNotFound);
  EXPECT_TRUE(t.store->ListFlights(site)->empty());
  EXPECT_EQ(t.store->LoadDetections(second).status().code(), absl::StatusCode::kNotFound);
  EXPECT_EQ(t.store->PendingReclassification(site).value(), 0);
}

// Model versions: another site's model is refused (export and import it instead), an
// unknown id is NOT_FOUND, corrupt model files are INVALID_ARGUMENT and store nothing.
TEST(SiteStateTest, ModelVersionsActivateOnlyTheirSiteAndImportsAreValidated) {
  TestSites t;
  ASSERT_TRUE(t.models.Init(DIGMAP_DEFAULT_MODEL).ok());
  const std::int64_t a = t.AddSite("a");
  const std::int64_t b = t.AddSite("b");
  const ModelRecord def = t.state->ExportModel(t.models.Get(a)->record.id).value();
  const std::string bytes(def.bytes.begin(), def.bytes.end());
  auto imported = t.state->ImportModel(a, bytes, "copy of the default");
  ASSERT_TRUE(imported.ok()) << imported.status();
  EXPECT_EQ(imported->record.site_id, a);
  EXPECT_EQ(t.models.Get(a)->record.id, imported->record.id);
  EXPECT_EQ(t.state->ActivateModel(b, imported->record.id).status().code(),
            absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(t.state->ActivateModel(b, 999999).status().code(), absl::StatusCode::kNotFound);
  const std::size_t versions = t.state->ListModels(b)->size();
  std::string garbled = bytes;  // the forest's payload overwritten in the middle
  garbled.replace(garbled.size() / 2, 256, std::string(256, '\xff'));
  std::string other_version = bytes;
  other_version.replace(other_version.find("DIGMAP-RF"), 9, "DIGMAP-XX");
  for (const std::string& bad :
       {std::string(), std::string("not a model"), bytes.substr(0, bytes.size() / 2), garbled,
        other_version, std::string(kMaxModelBytes + 1, 'x')}) {
    const auto st = t.state->ImportModel(b, bad, "bad").status();
    EXPECT_EQ(st.code(), absl::StatusCode::kInvalidArgument) << st;
  }
  EXPECT_EQ(t.state->ListModels(b)->size(), versions) << "a refused import stores nothing";
  // Roll back: the default again.
  ASSERT_TRUE(t.state->ActivateModel(a, def.id).ok());
  EXPECT_EQ(t.models.Get(a)->record.id, def.id);
}

}  // namespace
}  // namespace digmap::server
