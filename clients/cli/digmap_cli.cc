// digmap: command-line client of digmapd. Every RPC is a subcommand, declared once in the
// command table (name, flags, synopsis, help text, handler) from which the usage, the
// per-command help (`digmap help CMD`, `digmap CMD --help`) and the flag checks are made.
// --json prints the raw response as JSON, otherwise a human summary.
// Exit status: 0 success; 1 the server answered with an error (or `health` is not SERVING);
// 2 a usage error: unknown command or flag, missing or malformed argument (named).
// Usage errors are thrown as UsageError inside this file and turned into exit status 2 in
// main(); nothing throws across a module boundary.
#include <google/protobuf/struct.pb.h>
#include <google/protobuf/util/json_util.h>
#include <grpcpp/grpcpp.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <functional>
#include <iostream>
#include <map>
#include <mutex>
#include <optional>
#include <set>
#include <sstream>
#include <stdexcept>
#include <string>
#include <thread>
#include <type_traits>
#include <vector>

#include "absl/status/status.h"
#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_join.h"
#include "absl/strings/str_split.h"
#include "digmap/v1/detection.grpc.pb.h"
#include "digmap/v1/export.grpc.pb.h"
#include "digmap/v1/flight.grpc.pb.h"
#include "digmap/v1/operations.grpc.pb.h"
#include "digmap/v1/query.grpc.pb.h"
#include "digmap/v1/reloc.grpc.pb.h"
#include "digmap/v1/semantic_map.grpc.pb.h"
#include "digmap/v1/server.grpc.pb.h"
#include "digmap/v1/site.grpc.pb.h"
#include "digmap/v1/surface.grpc.pb.h"
#include "grpc/health/v1/health.grpc.pb.h"

namespace {

namespace v1 = digmap::v1;
namespace pb = google::protobuf;

// A malformed command line; main() prints it and exits with status 2.
class UsageError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// ---------------------------------------------------------------------------------------
// Arguments

// One flag of a command: "--name VALUE", or a switch when `value` is empty.
struct Flag {
  std::string name;   // without the leading "--"
  std::string value;  // placeholder of the value in the help ("ID", "X,Y"); "" = a switch
  bool required = false;
  std::string help;
};

Flag Required(std::string name, std::string value, std::string help) {
  return {std::move(name), std::move(value), true, std::move(help)};
}
Flag Optional(std::string name, std::string value, std::string help) {
  return {std::move(name), std::move(value), false, std::move(help)};
}
Flag Switch(std::string name, std::string help) {
  return {std::move(name), "", false, std::move(help)};
}

// Flags every command accepts, before or after the command's name.
const std::vector<Flag>& GlobalFlags() {
  static const std::vector<Flag> flags = {
      Optional("server", "HOST:PORT", "digmapd's address (default 127.0.0.1:50051)"),
      Optional("timeout", "S", "deadline of each call [s] (default 600; health: 5)"),
      Optional("token", "TOKEN",
               "API token (default: $DIGMAP_TOKEN), sent as 'authorization: Bearer'"),
      Optional("ca", "FILE", "connect with TLS, trusting the CA certificate(s) in this PEM file"),
      Optional("client-cert", "FILE", "mTLS: this client's certificate (PEM; with --ca)"),
      Optional("client-key", "FILE", "mTLS: this client's private key (PEM; with --ca)"),
      Switch("json", "print the response as JSON instead of a summary"),
      Switch("help", "print this help and exit")};
  return flags;
}

// An integer argument; `what` names it in the error ("--site", "ID").
std::int64_t ParseInt(const std::string& text, const std::string& what) {
  std::int64_t v = 0;
  if (!absl::SimpleAtoi(text, &v)) {
    throw UsageError(absl::StrCat(what, ": '", text, "' is not an integer"));
  }
  return v;
}

// A finite number; `what` names it in the error.
double ParseNum(const std::string& text, const std::string& what) {
  double v = 0;
  if (!absl::SimpleAtod(text, &v) || !std::isfinite(v)) {
    throw UsageError(absl::StrCat(what, ": '", text, "' is not a number"));
  }
  return v;
}

// "A,B[,C]": between `min_n` and `max_n` comma-separated numbers (`shape` for the message).
std::vector<double> ParseNums(const std::string& text, const std::string& what,
                              const std::string& shape, std::size_t min_n, std::size_t max_n) {
  std::vector<std::string> parts = absl::StrSplit(text, ',');
  if (parts.size() < min_n || parts.size() > max_n) {
    throw UsageError(absl::StrCat(what, ": expected ", shape, " but got '", text, "'"));
  }
  std::vector<double> out;
  for (const auto& p : parts) out.push_back(ParseNum(p, what));
  return out;
}

std::pair<double, double> ParsePair(const std::string& text, const std::string& what) {
  const auto v = ParseNums(text, what, "X,Y", 2, 2);
  return {v[0], v[1]};
}

// Parsed "--key value" / "--key=value" options and positional arguments of one command.
struct Args {
  std::map<std::string, std::string> opts;
  std::vector<std::string> pos;

  [[nodiscard]] bool Has(const std::string& k) const { return opts.count(k) > 0; }
  [[nodiscard]] std::string Get(const std::string& k, const std::string& def = "") const {
    auto it = opts.find(k);
    return it == opts.end() ? def : it->second;
  }
  // The flag's value; a UsageError naming it when absent.
  [[nodiscard]] std::string Need(const std::string& k) const {
    auto it = opts.find(k);
    if (it == opts.end()) throw UsageError("missing required flag --" + k);
    return it->second;
  }
  [[nodiscard]] double Num(const std::string& k, double def) const {
    return Has(k) ? ParseNum(Get(k), "--" + k) : def;
  }
  [[nodiscard]] std::int64_t Int(const std::string& k) const { return ParseInt(Need(k), "--" + k); }
  [[nodiscard]] std::int64_t Int(const std::string& k, std::int64_t def) const {
    return Has(k) ? Int(k) : def;
  }
  [[nodiscard]] std::pair<double, double> Pair(const std::string& k) const {
    return ParsePair(Need(k), "--" + k);
  }
  // Positional argument `i` as an integer; `what` is its name in the synopsis ("ID").
  [[nodiscard]] std::int64_t PosInt(std::size_t i, const std::string& what) const {
    if (i >= pos.size()) throw UsageError("missing " + what);
    return ParseInt(pos[i], what);
  }
};

const Flag* FindFlag(const std::vector<Flag>& flags, const std::string& name) {
  for (const auto& f : flags) {
    if (f.name == name) return &f;
  }
  return nullptr;
}

// Parses args[first..] against `flags` and the global flags. `stop_at_positional`: the
// global flags before the command (parsing stops at the first non-flag).
std::size_t ParseInto(const std::vector<std::string>& args, std::size_t first,
                      const std::vector<Flag>& flags, bool stop_at_positional, Args& out) {
  std::size_t i = first;
  for (; i < args.size(); ++i) {
    std::string s = args[i];
    if (s == "-h") s = "--help";
    if (s.rfind("--", 0) != 0 || s == "--") {
      if (stop_at_positional) break;
      out.pos.push_back(s);
      continue;
    }
    s = s.substr(2);
    std::optional<std::string> value;
    if (auto eq = s.find('='); eq != std::string::npos) {
      value = s.substr(eq + 1);
      s = s.substr(0, eq);
    }
    const Flag* f = FindFlag(flags, s);
    if (f == nullptr) f = FindFlag(GlobalFlags(), s);
    if (f == nullptr) throw UsageError("unknown flag --" + s);
    if (f->value.empty()) {
      if (value) throw UsageError("--" + s + " takes no value");
      out.opts[s] = "1";
    } else if (value) {
      out.opts[s] = *value;
    } else if (i + 1 < args.size()) {
      out.opts[s] = args[++i];
    } else {
      throw UsageError("--" + s + " needs a value (" + f->value + ")");
    }
  }
  return i;
}

// ---------------------------------------------------------------------------------------
// The channel and output

class Client {
 public:
  Client(const Args& args, double default_timeout_s)
      : json_(args.Has("json")), timeout_s_(args.Num("timeout", default_timeout_s)) {
    if (timeout_s_ <= 0) throw UsageError("--timeout must be positive");
    grpc::ChannelArguments ch;
    ch.SetMaxReceiveMessageSize(256 << 20);
    channel_ =
        grpc::CreateCustomChannel(args.Get("server", "127.0.0.1:50051"), Credentials(args), ch);
    const char* env = std::getenv("DIGMAP_TOKEN");
    token_ = args.Get("token", env != nullptr ? env : "");
  }

  std::unique_ptr<grpc::ClientContext> Ctx() const {
    auto ctx = std::make_unique<grpc::ClientContext>();
    ctx->set_deadline(std::chrono::system_clock::now() +
                      std::chrono::milliseconds(static_cast<long>(timeout_s_ * 1000)));
    Authorize(*ctx);
    return ctx;
  }
  // Adds the token to a context made elsewhere (long-lived streams).
  void Authorize(grpc::ClientContext& ctx) const {
    // Metadata rather than call credentials: gRPC sends those over TLS only, and digmapd
    // may check tokens on loopback plaintext too.
    if (!token_.empty()) ctx.AddMetadata("authorization", "Bearer " + token_);
  }
  std::shared_ptr<grpc::Channel> channel() const { return channel_; }
  bool json() const { return json_; }

  // Prints the message as JSON (with --json) or runs `human`. Returns the exit code.
  int Print(const grpc::Status& st, const pb::Message& msg,
            const std::function<void()>& human) const {
    if (!PrintError(st)) return 1;
    if (json_) {
      std::cout << ToJson(msg, true);
    } else {
      human();
    }
    return 0;
  }

  // False (after printing it) for an error status.
  static bool PrintError(const grpc::Status& st) {
    if (st.ok()) return true;
    std::fprintf(stderr, "error: %s: %s\n", StatusName(st.error_code()).c_str(),
                 st.error_message().c_str());
    return false;
  }

  // TLS when --ca is given (with --client-cert/--client-key: mTLS), else plaintext.
  static std::shared_ptr<grpc::ChannelCredentials> Credentials(const Args& args) {
    if (!args.Has("ca")) {
      if (args.Has("client-cert") || args.Has("client-key")) {
        throw UsageError("--client-cert and --client-key need --ca");
      }
      return grpc::InsecureChannelCredentials();
    }
    if (args.Has("client-cert") != args.Has("client-key")) {
      throw UsageError("--client-cert and --client-key go together");
    }
    grpc::SslCredentialsOptions tls;
    tls.pem_root_certs = ReadPem(args.Get("ca", ""), "--ca");
    if (args.Has("client-cert")) {
      tls.pem_cert_chain = ReadPem(args.Get("client-cert", ""), "--client-cert");
      tls.pem_private_key = ReadPem(args.Get("client-key", ""), "--client-key");
    }
    return grpc::SslCredentials(tls);
  }
  static std::string ReadPem(const std::string& path, const char* flag) {
    std::ifstream in(path, std::ios::binary);
    std::stringstream text;
    if (!in || !(text << in.rdbuf()))
      throw UsageError(absl::StrCat(flag, ": cannot read '", path, "'"));
    return text.str();
  }

  static std::string ToJson(const pb::Message& msg, bool pretty) {
    std::string out;
    pb::util::JsonPrintOptions opts;
    opts.add_whitespace = pretty;
    opts.preserve_proto_field_names = true;
    (void)pb::util::MessageToJsonString(msg, &out, opts);
    return out;
  }

  // "INVALID_ARGUMENT", ...: gRPC's codes are abseil's, one to one.
  static std::string StatusName(grpc::StatusCode c) {
    return absl::StatusCodeToString(static_cast<absl::StatusCode>(c));
  }

 private:
  bool json_;
  double timeout_s_;
  std::string token_;
  std::shared_ptr<grpc::Channel> channel_;
};

// Calls the unary RPC `rpc` with the call's deadline and prints the answer: JSON with --json,
// else human(response). Returns the exit code (Client::Print).
template <typename Stub, typename Req, typename Resp>
int Unary(const Client& c, grpc::Status (Stub::*rpc)(grpc::ClientContext*, const Req&, Resp*),
          const Req& req, const std::type_identity_t<std::function<void(const Resp&)>>& human) {
  Stub stub(c.channel());
  Resp resp;
  const grpc::Status st = (stub.*rpc)(c.Ctx().get(), req, &resp);
  return c.Print(st, resp, [&] { human(resp); });
}

// A command whose request holds only the site id (--site): Unary() on `rpc`, printing with
// `human`.
template <typename Req, typename Stub, typename Resp>
std::function<int(const Client&, const Args&)> BySite(
    grpc::Status (Stub::*rpc)(grpc::ClientContext*, const Req&, Resp*),
    std::type_identity_t<std::function<void(const Resp&)>> human) {
  return [rpc, human](const Client& c, const Args& a) {
    Req req;
    req.set_site_id(a.Int("site"));
    return Unary(c, rpc, req, human);
  };
}

v1::ObjectClass ParseClass(const std::string& name) {
  std::string upper = "OBJECT_CLASS_";
  for (char c : name) upper += static_cast<char>(std::toupper(static_cast<unsigned char>(c)));
  v1::ObjectClass c;
  if (!v1::ObjectClass_Parse(upper, &c) || c == v1::OBJECT_CLASS_UNSPECIFIED) {
    throw UsageError("unknown class '" + name + "'");
  }
  return c;
}

std::string ClassName(v1::ObjectClass c) {
  std::string n = v1::ObjectClass_Name(c);
  if (n.rfind("OBJECT_CLASS_", 0) == 0) n = n.substr(13);
  for (auto& ch : n) ch = static_cast<char>(std::tolower(static_cast<unsigned char>(ch)));
  return n;
}

void PrintSite(const v1::Site& s) {
  std::printf("site %lld '%s': %s, origin (%.3f, %.3f), %d x %d cells of %.3f m, %d flights\n",
              static_cast<long long>(s.id()), s.name().c_str(), s.grid().crs().c_str(),
              s.grid().origin_x(), s.grid().origin_y(), s.grid().rows(), s.grid().cols(),
              s.grid().cell_size(), s.num_flights());
}

void PrintFlight(const v1::Flight& f) {
  std::printf("flight %lld (site %lld) %s %s: %lld detections, hash %.12s\n",
              static_cast<long long>(f.id()), static_cast<long long>(f.site_id()),
              f.capture_time().c_str(), v1::FlightState_Name(f.state()).c_str(),
              static_cast<long long>(f.num_detections()), f.content_hash().c_str());
}

void PrintPath(const char* label, const v1::PathResult& p) {
  std::printf(
      "%s: %zu points, length %.1f m, cost %.1f, %.1f%% in frequently occupied areas, "
      "%.1f%% on site roads, %lld expansions, %.1f ms\n",
      label, static_cast<std::size_t>(p.points_size()), p.length_m(), p.cost(),
      100.0 * p.occupied_share(), 100.0 * p.road_share(), static_cast<long long>(p.expansions()),
      p.plan_ms());
}

void PrintFlights(const v1::ListFlightsResponse& r) {
  for (const auto& f : r.flights()) PrintFlight(f);
}

void PrintModel(const v1::ModelInfo& m) {
  std::printf("model %lld (site %lld): %s, mean IoU %.3f\n", static_cast<long long>(m.model_id()),
              static_cast<long long>(m.site_id()), m.description().c_str(), m.mean_iou());
}

// TrainClassifier's answer: the model, then its honest report (per class held-out IoU,
// accuracy, support and labels; warnings; the confusion matrix).
void PrintTrainingReport(const v1::ModelInfo& m) {
  PrintModel(m);
  std::printf("trained on %d labelled flights of the site", m.train_flights());
  if (m.other_site_flights() > 0) std::printf(" and %d of other sites", m.other_site_flights());
  std::printf("\n");
  if (m.held_out_flights() > 0) {
    std::printf("held out: %d labelled flights (the newest), each once, scored by a model of "
                "the others\n",
                m.held_out_flights());
  } else {
    std::printf("held out: none (scored on the newest flight, which fitted the weights)\n");
  }
  std::printf("%-22s %6s %9s %8s %7s\n", "class", "IoU", "accuracy", "support", "labels");
  for (const auto& s : m.evaluation()) {
    std::printf("%-22s %6.3f %9.3f %8d %7d\n", ClassName(s.object_class()).c_str(), s.iou(),
                s.accuracy(), s.support(), s.labels());
  }
  for (const auto& w : m.warnings()) std::printf("warning: %s\n", w.c_str());
  constexpr int kN = 8;  // 7 classes + none
  if (m.confusion_size() == kN * kN) {
    std::printf("confusion (rows: true, columns: predicted; none = missed / no true object)\n");
    std::printf("%-22s", "");
    for (int p = 0; p < kN; ++p) {
      const std::string n =
          p < kN - 1 ? ClassName(static_cast<v1::ObjectClass>(p + 1)) : std::string("none");
      std::printf(" %8.8s", n.c_str());
    }
    std::printf("\n");
    for (int t = 0; t < kN; ++t) {
      const std::string n =
          t < kN - 1 ? ClassName(static_cast<v1::ObjectClass>(t + 1)) : std::string("none");
      std::printf("%-22s", n.c_str());
      for (int p = 0; p < kN; ++p) {
        std::printf(" %8lld", static_cast<long long>(m.confusion(t * kN + p)));
      }
      std::printf("\n");
    }
  }
}

void PrintSurfaceModel(const v1::SurfaceModelInfo& m) {
  std::printf("surface model of site %lld (%s): %s; %lld trained cells\n",
              static_cast<long long>(m.site_id()), m.site_model() ? "site" : "default",
              m.description().c_str(), static_cast<long long>(m.trained_cells()));
}

void PrintSparseMap(const v1::SparseMap& m) {
  for (const auto& n : m.nodes()) {
    std::printf("%3d %-22s (%.2f, %.2f)\n", n.index(), n.category().c_str(), n.position().x(),
                n.position().y());
  }
}

void PrintMapFile(const v1::ExportSparseMapResponse& r) { std::printf("%s", r.map_file().c_str()); }

void PrintSession(const v1::StartRelocalizationResponse& r) {
  std::printf("session %s over %d nodes\n", r.session_id().c_str(), r.num_nodes());
}

void PrintObserve(const v1::ObserveResponse& r) {
  std::printf(
      "step %d: %d candidates%s; best (%.2f, %.2f) +- %.2f m, heading %.3f rad, score %.0f, "
      "margin %.0f\n",
      r.step(), r.candidates_size(), r.converged() ? ", converged" : "", r.best().pose().x(),
      r.best().pose().y(), r.best().position_sigma_m(), r.best().pose().yaw(), r.best().score(),
      r.margin());
}

std::string ReadFile(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw UsageError("cannot read '" + path + "'");
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

v1::FlightFormat FormatOf(const std::string& path, const std::string& given) {
  std::string f = given;
  if (f.empty()) {
    const auto dot = path.rfind('.');
    f = dot == std::string::npos ? "" : path.substr(dot + 1);
  }
  if (f == "tif" || f == "tiff" || f == "geotiff") return v1::FLIGHT_FORMAT_GEOTIFF;
  if (f == "pcd") return v1::FLIGHT_FORMAT_PCD;
  if (f == "ply") return v1::FLIGHT_FORMAT_PLY;
  if (f == "las") return v1::FLIGHT_FORMAT_LAS;
  throw UsageError("unknown format '" + f + "' (use --format geotiff|pcd|ply|las)");
}

v1::FusionOptions FusionOptionsOf(const Args& a) {
  v1::FusionOptions opts;
  opts.set_window_days(static_cast<int>(a.Int("window", 0)));
  opts.set_half_life_days(a.Num("half-life", 0));
  opts.set_region_threshold(static_cast<float>(a.Num("threshold", 0)));
  return opts;
}

std::vector<Flag> FusionFlags() {
  return {Optional("window", "N", "fuse only the latest N days (default all)"),
          Optional("half-life", "D", "weight of a day halves every D days (default: none)"),
          Optional("threshold", "T", "potential above which a cell is in a region")};
}

// ---------------------------------------------------------------------------------------
// Upload progress

std::string Bytes(double b) {
  const char* units[] = {"B", "KiB", "MiB", "GiB", "TiB"};
  int u = 0;
  while (b >= 1024 && u < 4) {
    b /= 1024;
    ++u;
  }
  char buf[32];
  std::snprintf(buf, sizeof buf, u == 0 ? "%.0f %s" : "%.1f %s", b, units[u]);
  return buf;
}

// Upload progress on stderr. While sending: bytes sent of the total, bytes/s and the ETA;
// then the server's processing stages (WatchUploads). kBar (stderr is a terminal): each phase
// is one line redrawn in place, every frame erases the rest of the line (no stray
// characters), and the line ends at 100% on success. kLines: plain lines, one when sending
// ends and one per processing stage. kOff: nothing. Thread-safe (the stages arrive on the
// watcher's thread).
class ProgressDisplay {
 public:
  enum class Mode { kOff, kBar, kLines };

  ProgressDisplay(Mode mode, std::int64_t total_bytes)
      : mode_(mode), total_(total_bytes), start_(Clock::now()) {}

  // `sent`: bytes sent so far, of total_bytes.
  void Sent(std::int64_t sent) {
    std::lock_guard lock(mu_);
    sent_ = sent;
    const auto now = Clock::now();
    if (mode_ == Mode::kBar && (now - last_draw_ > std::chrono::milliseconds(50))) {
      last_draw_ = now;
      Draw(SendingFrame(), false);
    }
  }

  void SendingDone() {
    std::lock_guard lock(mu_);
    sending_done_ = true;
    sent_ = total_;
    if (mode_ == Mode::kBar) Draw(SendingFrame(), true);
    if (mode_ == Mode::kLines) {
      const double s = Seconds();
      std::fprintf(stderr, "sent %s in %.1f s (%s/s)\n", Bytes(static_cast<double>(total_)).c_str(),
                   s, Bytes(static_cast<double>(total_) / std::max(s, 1e-3)).c_str());
    }
    if (!stage_.empty()) DrawStage(false);
  }

  // A stage reported by the server: overall fraction in [0, 1] and its name. Receiving is
  // shown by Sent() instead.
  void Stage(v1::Stage stage, double fraction, const std::string& message) {
    std::lock_guard lock(mu_);
    if (finished_ || stage == v1::STAGE_RECEIVING) return;
    const bool changed = message != stage_;
    fraction_ = std::clamp(fraction, 0.0, 1.0);
    stage_ = message;
    if (sending_done_ && (mode_ == Mode::kBar || changed)) DrawStage(false);
  }

  // The upload's end: on success the processing line ends at 100% with `message`.
  void Finish(bool ok, const std::string& message) {
    std::lock_guard lock(mu_);
    if (finished_) return;
    finished_ = true;
    if (!sending_done_) {
      if (mode_ == Mode::kBar) std::fputc('\n', stderr);
      return;
    }
    // A plain line only when it says something new (the server's last stage may be it).
    const bool shown = stage_ == message && fraction_ >= 1.0;
    if (ok) {
      fraction_ = 1.0;
      stage_ = message;
    }
    if (mode_ == Mode::kBar || (ok && !shown)) DrawStage(true);
  }

 private:
  using Clock = std::chrono::steady_clock;

  double Seconds() const { return std::chrono::duration<double>(Clock::now() - start_).count(); }

  static std::string Bar(double fraction) {
    constexpr int kWidth = 30;
    const int filled = static_cast<int>(std::floor(fraction * kWidth + 1e-9));
    char pct[8];
    std::snprintf(pct, sizeof pct, "%3.0f%%", std::floor(100 * fraction + 1e-9));
    return absl::StrCat("[", std::string(filled, '#'), std::string(kWidth - filled, '.'), "] ",
                        pct);
  }

  std::string SendingFrame() const {
    const double f = total_ > 0 ? static_cast<double>(sent_) / static_cast<double>(total_) : 1.0;
    const double s = Seconds();
    const double rate = static_cast<double>(sent_) / std::max(s, 1e-3);
    std::string eta = "--";
    if (sent_ >= total_) {
      eta = absl::StrCat(static_cast<int>(std::lround(s)), " s total");
    } else if (rate > 0) {
      eta = absl::StrCat(
          "ETA ", static_cast<int>(std::ceil(static_cast<double>(total_ - sent_) / rate)), " s");
    }
    return absl::StrCat("sending    ", Bar(f), "  ", Bytes(static_cast<double>(sent_)), " of ",
                        Bytes(static_cast<double>(total_)), "  ", Bytes(rate), "/s  ", eta);
  }

  void DrawStage(bool final_frame) {
    if (mode_ == Mode::kBar) {
      Draw(absl::StrCat("processing ", Bar(fraction_), "  ", stage_), final_frame);
    } else if (mode_ == Mode::kLines) {
      std::fprintf(stderr, "processing %3.0f%% %s\n", std::floor(100 * fraction_ + 1e-9),
                   stage_.c_str());
    }
  }

  // "\r" + frame + erase to the end of the line; a newline after the final frame.
  static void Draw(const std::string& frame, bool final_frame) {
    std::fprintf(stderr, "\r%s\033[K%s", frame.c_str(), final_frame ? "\n" : "");
    std::fflush(stderr);
  }

  std::mutex mu_;
  const Mode mode_;
  const std::int64_t total_;
  const Clock::time_point start_;
  Clock::time_point last_draw_{};
  std::int64_t sent_ = 0;
  bool sending_done_ = false;
  bool finished_ = false;
  double fraction_ = 0;
  std::string stage_;
};

int Upload(const Client& c, const Args& a) {
  const std::string file = ReadFile(a.Need("file"));
  const std::string ortho = a.Has("ortho") ? ReadFile(a.Get("ortho")) : "";
  const std::int64_t site_id = a.Int("site");
  v1::UploadFlightRequest msg;
  auto* h = msg.mutable_header();
  h->set_site_id(site_id);
  h->set_capture_time(a.Need("time"));
  h->set_format(FormatOf(a.Need("file"), a.Get("format")));
  h->set_total_bytes(static_cast<std::int64_t>(file.size()));
  h->set_ortho_bytes(static_cast<std::int64_t>(ortho.size()));

  auto mode = ProgressDisplay::Mode::kOff;
  if (!c.json() && !a.Has("no-progress")) {
    mode = isatty(fileno(stderr)) ? ProgressDisplay::Mode::kBar : ProgressDisplay::Mode::kLines;
  }
  ProgressDisplay progress(mode, static_cast<std::int64_t>(file.size() + ortho.size()));
  auto stub = v1::FlightService::NewStub(c.channel());
  // The server-side stages, from WatchUploads, on a second thread.
  grpc::ClientContext watch_ctx;
  c.Authorize(watch_ctx);
  std::thread watcher;
  if (mode != ProgressDisplay::Mode::kOff) {
    watcher = std::thread([&] {
      v1::WatchUploadsRequest req;
      req.set_site_id(site_id);
      auto reader = stub->WatchUploads(&watch_ctx, req);
      v1::UploadProgress p;
      while (reader->Read(&p)) progress.Stage(p.stage(), p.fraction(), p.message());
      (void)reader->Finish();
    });
  }
  v1::UploadFlightResponse resp;
  auto ctx = c.Ctx();
  auto writer = stub->UploadFlight(ctx.get(), &resp);
  bool ok = writer->Write(msg);
  constexpr std::size_t kChunk = 1 << 20;
  std::int64_t sent = 0;
  for (const auto& [data, is_ortho] : {std::pair{&file, false}, std::pair{&ortho, true}}) {
    for (std::size_t off = 0; ok && off < data->size(); off += kChunk) {
      const std::string chunk = data->substr(off, kChunk);
      if (is_ortho) {
        msg.set_ortho_chunk(chunk);
      } else {
        msg.set_chunk(chunk);
      }
      ok = writer->Write(msg);
      sent += static_cast<std::int64_t>(chunk.size());
      progress.Sent(sent);
    }
  }
  if (ok) progress.SendingDone();
  writer->WritesDone();
  const grpc::Status st = writer->Finish();
  progress.Finish(st.ok(), resp.duplicate() ? "already stored" : "done");
  if (watcher.joinable()) {
    watch_ctx.TryCancel();
    watcher.join();
  }
  return c.Print(st, resp, [&] {
    PrintFlight(resp.flight());
    std::printf("%s in %.2f s\n", resp.duplicate() ? "already stored (duplicate)" : "processed",
                resp.processing_seconds());
  });
}

// ---------------------------------------------------------------------------------------
// Relocalization

// The landmark categories of a site's sparse map; empty when it cannot be fetched (the
// server then answers for itself).
std::set<std::string> KnownCategories(const Client& c, std::int64_t site_id) {
  auto stub = v1::RelocalizationService::NewStub(c.channel());
  v1::GetSparseMapRequest req;
  req.set_site_id(site_id);
  v1::SparseMap resp;
  if (!stub->GetSparseMap(c.Ctx().get(), req, &resp).ok()) return {};
  std::set<std::string> out;
  for (const auto& n : resp.nodes()) out.insert(n.category());
  return out;
}

// The session's site: --site, else the site the server names in its session ids
// ("s<site>-..."); nullopt when neither says.
std::optional<std::int64_t> SessionSite(const Args& a, const std::string& session) {
  if (a.Has("site")) return a.Int("site");
  std::int64_t site = 0;
  const auto dash = session.find('-');
  if (session.size() > 1 && session[0] == 's' && dash != std::string::npos &&
      absl::SimpleAtoi(session.substr(1, dash - 1), &site)) {
    return site;
  }
  return std::nullopt;
}

// Rejects a category the site's sparse map lacks (the tracker would match no node).
void CheckCategory(const std::set<std::string>& known, const std::string& category,
                   const std::string& what) {
  if (known.empty() || category.empty() || known.count(category)) return;
  throw UsageError(absl::StrCat(what, ": unknown landmark category '", category,
                                "'; the site's sparse map has: ", absl::StrJoin(known, ", ")));
}

// "CATEGORY:DISTANCE".
void ParseSide(const std::string& text, const std::string& what, v1::SideObservation* out) {
  const auto colon = text.rfind(':');
  if (colon == std::string::npos || colon == 0) {
    throw UsageError(absl::StrCat(what, ": expected CATEGORY:DIST but got '", text, "'"));
  }
  out->set_category(text.substr(0, colon));
  out->set_distance_m(ParseNum(text.substr(colon + 1), what));
}

// "F[,L[,YAW]]".
void ParseOdom(const std::string& text, v1::ObserveRequest* req) {
  const auto v = ParseNums(text, "--odom", "F[,L[,YAW]]", 1, 3);
  req->set_odom_forward_m(v[0]);
  req->set_odom_left_m(v.size() > 1 ? v[1] : 0.0);
  req->set_odom_yaw_rad(v.size() > 2 ? v[2] : 0.0);
}

int Observe(const Client& c, const Args& a) {
  v1::ObserveRequest req;
  req.set_session_id(a.Need("session"));
  if (a.Has("left")) ParseSide(a.Get("left"), "--left", req.mutable_left());
  if (a.Has("right")) ParseSide(a.Get("right"), "--right", req.mutable_right());
  if (a.Has("odom")) ParseOdom(a.Get("odom"), &req);
  if (req.has_left() || req.has_right()) {
    if (auto site = SessionSite(a, req.session_id())) {
      const auto known = KnownCategories(c, *site);
      CheckCategory(known, req.left().category(), "--left");
      CheckCategory(known, req.right().category(), "--right");
    }
  }
  return Unary(c, &v1::RelocalizationService::Stub::Observe, req, PrintObserve);
}

// Observations from a CSV file with a header line; the columns used (any order, others
// ignored, e.g. digmap-sim's drive.csv): left_category, left_distance, right_category,
// right_distance, odom_forward, odom_left, odom_yaw. An empty category = nothing seen.
std::vector<v1::ObserveRequest> ReadObservations(std::istream& in, const std::string& name) {
  std::string line;
  if (!std::getline(in, line)) throw UsageError(name + ": empty (expected a CSV header)");
  std::map<std::string, std::size_t> col;
  std::vector<std::string> header = absl::StrSplit(line, ',');
  for (std::size_t i = 0; i < header.size(); ++i) col[header[i]] = i;
  const bool any = col.count("left_category") || col.count("right_category");
  if (!any) {
    throw UsageError(name + ": the header names neither left_category nor right_category");
  }
  std::vector<v1::ObserveRequest> out;
  for (int row = 2; std::getline(in, line); ++row) {
    if (line.empty()) continue;
    std::vector<std::string> cells = absl::StrSplit(line, ',');
    auto cell = [&](const char* key) -> std::string {
      auto it = col.find(key);
      return it == col.end() || it->second >= cells.size() ? "" : cells[it->second];
    };
    auto num = [&](const char* key) {
      const std::string v = cell(key);
      return v.empty() ? 0.0 : ParseNum(v, absl::StrCat(name, " line ", row, " ", key));
    };
    v1::ObserveRequest req;
    for (const char* side : {"left", "right"}) {
      const std::string category = cell(absl::StrCat(side, "_category").c_str());
      if (category.empty()) continue;
      auto* s = side[0] == 'l' ? req.mutable_left() : req.mutable_right();
      s->set_category(category);
      s->set_distance_m(num(absl::StrCat(side, "_distance").c_str()));
    }
    req.set_odom_forward_m(num("odom_forward"));
    req.set_odom_left_m(num("odom_left"));
    req.set_odom_yaw_rad(num("odom_yaw"));
    out.push_back(std::move(req));
  }
  return out;
}

int ObserveStream(const Client& c, const Args& a) {
  if (!a.Has("session") && !a.Has("site")) {
    throw UsageError("give --session S, or --site ID to run a session of its own");
  }
  const std::string file = a.Get("file", "-");
  std::vector<v1::ObserveRequest> steps;
  if (file == "-") {
    steps = ReadObservations(std::cin, "stdin");
  } else {
    std::ifstream in(file);
    if (!in) throw UsageError("cannot read '" + file + "'");
    steps = ReadObservations(in, file);
  }
  auto stub = v1::RelocalizationService::NewStub(c.channel());
  std::string session = a.Get("session");
  const bool own_session = session.empty();
  if (own_session) {
    v1::StartRelocalizationRequest req;
    req.set_site_id(a.Int("site"));
    v1::StartRelocalizationResponse resp;
    if (!Client::PrintError(stub->StartRelocalization(c.Ctx().get(), req, &resp))) return 1;
    session = resp.session_id();
    if (!c.json()) std::printf("session %s over %d nodes\n", session.c_str(), resp.num_nodes());
  }
  if (auto site = SessionSite(a, session)) {
    const auto known = KnownCategories(c, *site);
    for (std::size_t i = 0; i < steps.size(); ++i) {
      const std::string what = absl::StrCat(file == "-" ? "stdin" : file, " row ", i + 1);
      CheckCategory(known, steps[i].left().category(), what + " left");
      CheckCategory(known, steps[i].right().category(), what + " right");
    }
  }
  // One response per request, in lockstep on one stream.
  auto ctx = c.Ctx();
  auto stream = stub->ObserveStream(ctx.get());
  const bool until_converged = a.Has("until-converged");
  v1::ObserveResponse resp;
  bool converged = false;
  for (auto& req : steps) {
    req.set_session_id(session);
    if (!stream->Write(req) || !stream->Read(&resp)) break;
    if (c.json()) {
      std::cout << Client::ToJson(resp, false) << "\n";
    } else {
      PrintObserve(resp);
    }
    converged = resp.converged();
    if (converged && until_converged) break;
  }
  stream->WritesDone();
  const grpc::Status st = stream->Finish();
  if (own_session) {
    v1::EndRelocalizationRequest req;
    req.set_session_id(session);
    v1::EndRelocalizationResponse end;
    (void)stub->EndRelocalization(c.Ctx().get(), req, &end);
  }
  if (!Client::PrintError(st)) return 1;
  if (!c.json() && until_converged && !converged) std::printf("not converged\n");
  return 0;
}

// ---------------------------------------------------------------------------------------
// The command table

using Handler = std::function<int(const Client&, const Args&)>;

struct Command {
  std::string name;   // one or two words: "health", "site create"
  std::string alias;  // another name, or ""
  std::string args;   // synopsis of the positional arguments ("ID", "DET=CLASS ...")
  std::size_t min_pos = 0, max_pos = 0;  // positional arguments allowed
  std::vector<Flag> flags;
  std::string summary;  // one line for the command list
  std::string help;     // what it does, for `digmap help CMD`
  Handler run;
  double default_timeout_s = 600;
};

constexpr std::size_t kAny = static_cast<std::size_t>(-1);

std::string Synopsis(const Command& c) {
  std::string s = "digmap " + c.name;
  for (const auto& f : c.flags) {
    const std::string text = "--" + f.name + (f.value.empty() ? "" : " " + f.value);
    absl::StrAppend(&s, " ", f.required ? text : "[" + text + "]");
  }
  if (!c.args.empty()) absl::StrAppend(&s, " ", c.args);
  return s;
}

// `text` wrapped at kHelpWidth columns, each of its lines on its own; wrapped lines start
// with `indent` spaces, and the first one continues a line already `first_column` wide.
constexpr std::size_t kHelpWidth = 92;
std::string Wrap(const std::string& text, std::size_t indent, std::size_t first_column = 0) {
  std::vector<std::string> lines;
  for (absl::string_view line : absl::StrSplit(text, '\n')) {
    std::string out;
    std::size_t column = lines.empty() ? first_column : 0;
    const std::size_t leading = line.find_first_not_of(' ');
    if (leading != absl::string_view::npos && leading > 0) {  // an indented example
      out.append(leading, ' ');
      column += leading;
    }
    bool line_empty = true;
    for (absl::string_view word : absl::StrSplit(line, ' ', absl::SkipEmpty())) {
      if (!line_empty && column + 1 + word.size() > kHelpWidth) {
        absl::StrAppend(&out, "\n", std::string(indent, ' '));
        column = indent;
        line_empty = true;
      }
      if (!line_empty) {
        out += ' ';
        ++column;
      }
      absl::StrAppend(&out, word);
      column += word.size();
      line_empty = false;
    }
    lines.push_back(std::move(out));
  }
  return absl::StrJoin(lines, "\n");
}

std::string FlagLines(const std::vector<Flag>& flags) {
  constexpr std::size_t kColumn = 24;
  std::string out;
  for (const auto& f : flags) {
    std::string left = "  --" + f.name + (f.value.empty() ? "" : " " + f.value);
    left.resize(std::max(left.size() + 2, kColumn), ' ');
    absl::StrAppend(&out, left,
                    Wrap((f.required ? "(required) " : "") + f.help, kColumn, left.size()), "\n");
  }
  return out;
}

std::string HealthHelp() {
  return "Asks the gRPC health service (grpc.health.v1) for the server, or for one service "
         "with --service. Prints the status; exit status 0 when SERVING, 1 otherwise (NOT_SERVING, "
         "unknown service, or no answer within --timeout). Suitable as a container or "
         "load-balancer health probe:\n  digmap --server 127.0.0.1:50051 --timeout 3 health";
}

int Health(const Client& c, const Args& a) {
  auto stub = grpc::health::v1::Health::NewStub(c.channel());
  grpc::health::v1::HealthCheckRequest req;
  req.set_service(a.Get("service"));
  grpc::health::v1::HealthCheckResponse resp;
  auto st = stub->Check(c.Ctx().get(), req, &resp);
  const int rc = c.Print(st, resp, [&] {
    std::printf("%s\n",
                grpc::health::v1::HealthCheckResponse::ServingStatus_Name(resp.status()).c_str());
  });
  return rc == 0 && resp.status() == grpc::health::v1::HealthCheckResponse::SERVING ? 0 : 1;
}

int Info(const Client& c, const Args&) {
  return Unary(c, &v1::ServerInfo::Stub::GetServerInfo, v1::GetServerInfoRequest(),
               [&](const v1::GetServerInfoResponse& resp) {
                 std::printf("digmapd %s, up %lld s, data dir %s\n", resp.version().c_str(),
                             static_cast<long long>(resp.uptime_seconds()),
                             resp.data_dir().c_str());
               });
}

int Backup(const Client& c, const Args&) {
  return Unary(c, &v1::OperationsService::Stub::Backup, v1::BackupRequest(),
               [&](const v1::BackupResponse& r) {
                 std::printf("backup %s: %s, %lld sites, %lld flights, quick_check %s, %.2f s "
                             "(%d kept)\n",
                             r.file_name().c_str(), Bytes(static_cast<double>(r.bytes())).c_str(),
                             static_cast<long long>(r.sites()), static_cast<long long>(r.flights()),
                             r.quick_check().c_str(), r.seconds(), r.kept());
               });
}

int SiteCreate(const Client& c, const Args& a) {
  v1::CreateSiteRequest req;
  req.set_name(a.Need("name"));
  auto* g = req.mutable_grid();
  g->set_crs(a.Get("crs", "EPSG:6691"));
  const auto [ox, oy] = a.Pair("origin");
  g->set_origin_x(ox);
  g->set_origin_y(oy);
  g->set_cell_size(a.Num("cell", 0.25));
  if (g->cell_size() <= 0) throw UsageError("--cell must be positive");
  if (a.Has("size-m")) {
    const auto [w, h] = a.Pair("size-m");
    g->set_cols(static_cast<int>(std::lround(w / g->cell_size())));
    g->set_rows(static_cast<int>(std::lround(h / g->cell_size())));
  } else if (a.Has("rows") && a.Has("cols")) {
    g->set_rows(static_cast<int>(a.Int("rows")));
    g->set_cols(static_cast<int>(a.Int("cols")));
  } else {
    throw UsageError("give the site's size: --size-m W,H or --rows R --cols C");
  }
  if (a.Has("entrance")) {
    const auto e = ParseNums(a.Get("entrance"), "--entrance", "X,Y[,YAW]", 2, 3);
    req.mutable_entrance()->set_x(e[0]);
    req.mutable_entrance()->set_y(e[1]);
    req.mutable_entrance()->set_yaw(e.size() > 2 ? e[2] : 0.0);
  }
  return Unary(c, &v1::SiteService::Stub::CreateSite, req, PrintSite);
}

int SiteList(const Client& c, const Args&) {
  return Unary(c, &v1::SiteService::Stub::ListSites, v1::ListSitesRequest(),
               [&](const v1::ListSitesResponse& resp) {
                 for (const auto& s : resp.sites()) PrintSite(s);
               });
}

int SiteGet(const Client& c, const Args& a) {
  v1::GetSiteRequest req;
  req.set_site_id(a.PosInt(0, "ID"));
  return Unary(c, &v1::SiteService::Stub::GetSite, req, PrintSite);
}

int SiteDelete(const Client& c, const Args& a) {
  v1::DeleteSiteRequest req;
  req.set_site_id(a.PosInt(0, "ID"));
  return Unary(c, &v1::SiteService::Stub::DeleteSite, req, [&](const v1::DeleteSiteResponse&) {
    std::printf("deleted site %lld\n", static_cast<long long>(req.site_id()));
  });
}

int FlightGet(const Client& c, const Args& a) {
  v1::GetFlightRequest req;
  req.set_flight_id(a.PosInt(0, "ID"));
  return Unary(c, &v1::FlightService::Stub::GetFlight, req, PrintFlight);
}

int FlightDelete(const Client& c, const Args& a) {
  v1::DeleteFlightRequest req;
  req.set_flight_id(a.PosInt(0, "ID"));
  return Unary(c, &v1::FlightService::Stub::DeleteFlight, req,
               [&](const v1::DeleteFlightResponse&) {
                 std::printf("deleted flight %lld\n", static_cast<long long>(req.flight_id()));
               });
}

int Detections(const Client& c, const Args& a) {
  v1::ListDetectionsRequest req;
  req.set_flight_id(a.Int("flight"));
  if (a.Has("class")) req.add_classes(ParseClass(a.Get("class")));
  req.set_min_confidence(static_cast<float>(a.Num("min-confidence", 0)));
  return Unary(c, &v1::DetectionService::Stub::ListDetections, req,
               [&](const v1::ListDetectionsResponse& resp) {
                 for (const auto& d : resp.detections()) {
                   std::printf("%4lld %-22s %.2f  at (%.2f, %.2f)  %.1f x %.1f m, %.2f m high\n",
                               static_cast<long long>(d.id()), ClassName(d.object_class()).c_str(),
                               d.confidence(), d.box().center().x(), d.box().center().y(),
                               d.box().length(), d.box().width(), d.max_height());
                 }
               });
}

int Label(const Client& c, const Args& a) {
  v1::LabelDetectionsRequest req;
  req.set_flight_id(a.Int("flight"));
  for (const auto& p : a.pos) {
    const auto eq = p.find('=');
    if (eq == std::string::npos) throw UsageError("labels are DET=CLASS, got '" + p + "'");
    auto* l = req.add_labels();
    l->set_detection_id(ParseInt(p.substr(0, eq), "DET in '" + p + "'"));
    l->set_object_class(ParseClass(p.substr(eq + 1)));
  }
  return Unary(c, &v1::DetectionService::Stub::LabelDetections, req,
               [&](const v1::LabelDetectionsResponse& resp) {
                 std::printf("labelled %d detections\n", resp.labelled());
               });
}

// "X,Y;X,Y;..." appended to `polygon` (world coordinates).
void AddVertices(const std::string& text, const std::string& what, v1::Polygon* polygon) {
  for (absl::string_view vertex : absl::StrSplit(text, ';')) {
    const auto [x, y] = ParsePair(std::string(vertex), what);
    auto* v = polygon->add_vertices();
    v->set_x(x);
    v->set_y(y);
  }
}

int LabelArea(const Client& c, const Args& a) {
  v1::LabelAreaRequest req;
  req.set_flight_id(a.Int("flight"));
  req.set_object_class(ParseClass(a.Get("class")));
  if (a.Has("box") == !a.pos.empty()) {
    throw UsageError("give the area either as X,Y;X,Y;... or as --box CX,CY,LENGTH,WIDTH,YAW");
  }
  if (a.Has("box")) {
    const auto v = ParseNums(a.Get("box"), "--box", "CX,CY,LENGTH,WIDTH,YAW", 5, 5);
    auto* b = req.mutable_box();
    b->mutable_center()->set_x(v[0]);
    b->mutable_center()->set_y(v[1]);
    b->set_length(v[2]);
    b->set_width(v[3]);
    b->set_yaw(v[4]);
  } else {
    AddVertices(a.pos[0], "a vertex of the area", req.mutable_area());
  }
  return Unary(c, &v1::DetectionService::Stub::LabelArea, req, [&](const v1::AreaLabel& resp) {
    std::printf("area label %lld on flight %lld: %s, %d cells", static_cast<long long>(resp.id()),
                static_cast<long long>(resp.flight_id()),
                ClassName(resp.object_class()).c_str(), resp.num_cells());
    if (resp.replaced_detection_ids_size() > 0) {
      std::printf("; replaces detections");
      for (std::int64_t id : resp.replaced_detection_ids()) {
        std::printf(" %lld", static_cast<long long>(id));
      }
      std::printf(" in training");
    }
    std::printf("\n");
  });
}

int Train(const Client& c, const Args& a) {
  v1::TrainClassifierRequest req;
  req.set_site_id(a.Int("site"));
  if (a.Has("with-sites")) {
    for (absl::string_view id : absl::StrSplit(a.Get("with-sites"), ',')) {
      req.add_other_site_ids(ParseInt(std::string(id), "--with-sites"));
    }
  }
  return Unary(c, &v1::DetectionService::Stub::TrainClassifier, req, PrintTrainingReport);
}

int LabelNext(const Client& c, const Args& a) {
  v1::RankForLabellingRequest req;
  if (a.Has("flight") == a.Has("site")) throw UsageError("give --flight or --site");
  if (a.Has("flight")) req.set_flight_id(a.Int("flight"));
  if (a.Has("site")) req.set_site_id(a.Int("site"));
  req.set_limit(static_cast<int>(a.Has("limit") ? a.Int("limit") : 0));
  return Unary(c, &v1::DetectionService::Stub::RankForLabelling, req,
               [&](const v1::RankForLabellingResponse& resp) {
                 std::printf("%d unlabelled detections; the %d most uncertain (expected gain "
                             "%.2f):\n",
                             resp.unlabelled(), resp.candidates_size(), resp.expected_gain());
                 std::printf("%6s %5s %-22s %-22s %6s %7s %5s  at\n", "flight", "det", "class",
                             "or", "margin", "entropy", "gain");
                 for (const auto& k : resp.candidates()) {
                   std::printf("%6lld %5lld %-22s %-22s %6.3f %7.3f %5.2f  (%.2f, %.2f)\n",
                               static_cast<long long>(k.flight_id()),
                               static_cast<long long>(k.detection_id()),
                               ClassName(k.object_class()).c_str(),
                               ClassName(k.runner_up()).c_str(), k.margin(), k.vote_entropy(),
                               k.expected_gain(), k.box().center().x(), k.box().center().y());
                 }
               });
}

int SurfaceLabel(const Client& c, const Args& a) {
  // Regions as CLASS=X,Y;X,Y;X,Y (world coordinates); a raster file: one byte per cell.
  v1::LabelSurfaceRequest req;
  req.set_flight_id(a.Int("flight"));
  if (a.Has("raster")) req.set_raster(ReadFile(a.Get("raster")));
  for (const std::string& p : a.pos) {
    const auto eq = p.find('=');
    if (eq == std::string::npos) throw UsageError("regions are CLASS=X,Y;X,Y;..., got " + p);
    auto* r = req.add_regions();
    r->set_surface_class(p.substr(0, eq));
    AddVertices(p.substr(eq + 1), "a vertex of '" + p + "'", r->mutable_polygon());
  }
  return Unary(
      c, &v1::SurfaceService::Stub::LabelSurface, req, [&](const v1::LabelSurfaceResponse& resp) {
        std::printf("labelled %lld cells\n", static_cast<long long>(resp.labelled_cells()));
      });
}

int Map(const Client& c, const Args& a) {
  v1::GetSemanticMapRequest req;
  req.set_site_id(a.Int("site"));
  *req.mutable_options() = FusionOptionsOf(a);
  return Unary(c, &v1::SemanticMapService::Stub::GetSemanticMap, req,
               [&](const v1::GetSemanticMapResponse& resp) {
                 std::printf("%d days fused, %d regions\n", resp.days_used(), resp.regions_size());
                 for (const auto& r : resp.regions()) {
                   std::printf("  %-22s %8.1f m2  mean %.2f  max %.2f  seen on %d days\n",
                               ClassName(r.object_class()).c_str(), r.area_m2(), r.mean_potential(),
                               r.max_potential(), r.days_observed());
                 }
               });
}

int Render(const Client& c, const Args& a) {
  const std::string out = a.Need("out");
  v1::RenderMapRequest req;
  req.set_site_id(a.Int("site"));
  *req.mutable_options() = FusionOptionsOf(a);
  req.set_with_detections(a.Has("detections"));
  auto stub = v1::SemanticMapService::NewStub(c.channel());
  v1::RenderMapResponse resp;
  auto st = stub->RenderMap(c.Ctx().get(), req, &resp);
  if (!Client::PrintError(st)) return 1;
  std::ofstream file(out, std::ios::binary);
  file << resp.png();
  file.close();
  if (!file) throw UsageError("cannot write '" + out + "'");
  // What the PNG holds (RenderMap: the latest DEM as a hillshade, each class's fused area, a
  // legend; the latest flight's detections on request).
  std::vector<std::string> drawn = {"hillshade of the latest DEM", "fused class areas", "legend"};
  if (req.with_detections()) drawn.push_back("detections of the latest flight");
  pb::Struct info;
  auto& f = *info.mutable_fields();
  f["path"].set_string_value(out);
  f["site_id"].set_number_value(static_cast<double>(req.site_id()));
  f["width"].set_number_value(resp.width());
  f["height"].set_number_value(resp.height());
  f["png_bytes"].set_number_value(static_cast<double>(resp.png().size()));
  for (const auto& d : drawn) f["drawn"].mutable_list_value()->add_values()->set_string_value(d);
  auto& opts = *f["options"].mutable_struct_value()->mutable_fields();
  opts["window_days"].set_number_value(req.options().window_days());
  opts["half_life_days"].set_number_value(req.options().half_life_days());
  opts["region_threshold"].set_number_value(req.options().region_threshold());
  return c.Print(st, info, [&] {
    std::printf("wrote %s (%d x %d): %s\n", out.c_str(), resp.width(), resp.height(),
                absl::StrJoin(drawn, ", ").c_str());
  });
}

// ---------------------------------------------------------------------------------------
// Exports (ExportService): the streamed files are written into --out DIR

// A file name the server sent, checked to be a plain name: nothing is written outside DIR,
// whatever the server says.
bool PlainFileName(const std::string& name) {
  return !name.empty() && name.size() <= 128 && name.front() != '.' &&
         name.find_first_of("/\\") == std::string::npos;
}

int RunExport(const Client& c, const Args& a, v1::ExportRequest req) {
  req.set_site_id(a.Int("site"));
  if (a.Has("flight")) req.set_flight_id(a.Int("flight"));
  if (a.Has("name")) req.set_name(a.Get("name"));
  *req.mutable_options() = FusionOptionsOf(a);
  if (a.Has("cells") && a.Has("bounds")) throw UsageError("give --cells or --bounds, not both");
  if (a.Has("cells")) {
    const auto v = ParseNums(a.Get("cells"), "--cells", "ROW,COL,ROWS,COLS", 4, 4);
    auto* w = req.mutable_window()->mutable_cells();
    w->set_row(static_cast<int>(v[0]));
    w->set_col(static_cast<int>(v[1]));
    w->set_rows(static_cast<int>(v[2]));
    w->set_cols(static_cast<int>(v[3]));
  } else if (a.Has("bounds")) {
    const auto v = ParseNums(a.Get("bounds"), "--bounds", "MINX,MINY,MAXX,MAXY", 4, 4);
    auto* b = req.mutable_window()->mutable_bounds();
    b->set_min_x(v[0]);
    b->set_min_y(v[1]);
    b->set_max_x(v[2]);
    b->set_max_y(v[3]);
  }
  const std::string dir = a.Get("out", ".");
  struct Written {
    std::string path;
    std::int64_t bytes = 0;
    std::int64_t declared = 0;
    std::string media_type;
  };
  std::vector<Written> files;
  std::ofstream out;
  // Files are written as PATH.part and renamed when the stream ended well, so a failed
  // export leaves nothing that looks complete.
  auto discard = [&] {
    if (out.is_open()) out.close();
    for (const auto& f : files) std::remove((f.path + ".part").c_str());
  };
  auto stub = v1::ExportService::NewStub(c.channel());
  auto ctx = c.Ctx();
  auto reader = stub->Export(ctx.get(), req);
  v1::ExportChunk chunk;
  std::string failure;
  while (failure.empty() && reader->Read(&chunk)) {
    if (!chunk.file_name().empty()) {
      if (out.is_open()) out.close();
      if (!PlainFileName(chunk.file_name())) {
        failure = "the server sent an unsafe file name";
        break;
      }
      files.push_back({dir + "/" + chunk.file_name(), 0, chunk.file_bytes(), chunk.media_type()});
      out.open(files.back().path + ".part", std::ios::binary | std::ios::trunc);
      if (!out) failure = "cannot write '" + files.back().path + ".part'";
    } else if (files.empty()) {
      failure = "the server sent data before a file name";
    }
    if (!failure.empty()) break;
    out.write(chunk.data().data(), static_cast<std::streamsize>(chunk.data().size()));
    files.back().bytes += static_cast<std::int64_t>(chunk.data().size());
    if (!out) failure = "cannot write '" + files.back().path + ".part'";
  }
  if (!failure.empty()) ctx->TryCancel();
  const grpc::Status st = reader->Finish();
  if (out.is_open()) out.close();
  for (const auto& f : files) {
    if (failure.empty() && st.ok() && f.bytes != f.declared) {
      failure = absl::StrCat(f.path, ": got ", f.bytes, " bytes of ", f.declared);
    }
  }
  if (!failure.empty()) {
    discard();
    std::fprintf(stderr, "error: %s\n", failure.c_str());
    return 1;
  }
  if (!st.ok()) {
    discard();
    (void)Client::PrintError(st);
    return 1;
  }
  pb::Struct info;
  auto& list = *(*info.mutable_fields())["files"].mutable_list_value();
  for (const auto& f : files) {
    if (std::rename((f.path + ".part").c_str(), f.path.c_str()) != 0) {
      discard();
      std::fprintf(stderr, "error: cannot rename '%s.part'\n", f.path.c_str());
      return 1;
    }
    auto& entry = *list.add_values()->mutable_struct_value()->mutable_fields();
    entry["path"].set_string_value(f.path);
    entry["bytes"].set_number_value(static_cast<double>(f.bytes));
    entry["media_type"].set_string_value(f.media_type);
  }
  return c.Print(st, info, [&] {
    for (const auto& f : files) {
      std::printf("wrote %s (%s, %s)\n", f.path.c_str(), Bytes(static_cast<double>(f.bytes)).c_str(),
                  f.media_type.c_str());
    }
  });
}

// "dem" -> RASTER_LAYER_DEM, ...
v1::RasterLayer ParseRasterLayer(const std::string& name) {
  static const std::map<std::string, v1::RasterLayer> layers = {
      {"dem", v1::RASTER_LAYER_DEM},
      {"ground", v1::RASTER_LAYER_GROUND},
      {"height", v1::RASTER_LAYER_HEIGHT_ABOVE_GROUND},
      {"field", v1::RASTER_LAYER_FIELD},
      {"costmap", v1::RASTER_LAYER_COSTMAP},
      {"surface", v1::RASTER_LAYER_SURFACE_CLASSES}};
  auto it = layers.find(name);
  if (it == layers.end()) {
    throw UsageError("--layer: unknown raster layer '" + name +
                     "' (dem, ground, height, field, costmap, surface)");
  }
  return it->second;
}

int ExportRaster(const Client& c, const Args& a) {
  v1::ExportRequest req;
  auto* r = req.mutable_raster();
  r->set_layer(ParseRasterLayer(a.Need("layer")));
  if (a.Has("class")) r->set_object_class(ParseClass(a.Get("class")));
  r->set_vehicle(a.Get("vehicle"));
  r->set_obstacle_only(a.Has("obstacle-only"));
  r->set_cog(a.Has("cog"));
  r->set_compress(a.Get("compress"));
  return RunExport(c, a, std::move(req));
}

int ExportVector(const Client& c, const Args& a) {
  v1::ExportRequest req;
  auto* v = req.mutable_vector();
  const std::string format = a.Get("format", "gpkg");
  if (format == "gpkg") {
    v->set_format(v1::VECTOR_FORMAT_GEOPACKAGE);
  } else if (format == "geojson") {
    v->set_format(v1::VECTOR_FORMAT_GEOJSON);
  } else {
    throw UsageError("--format: 'gpkg' or 'geojson', not '" + format + "'");
  }
  if (a.Has("layers")) {
    for (absl::string_view l : absl::StrSplit(a.Get("layers"), ',', absl::SkipEmpty())) {
      v->add_layers(std::string(l));
    }
  }
  if (a.Has("vehicle")) {
    v->mutable_parking()->set_vehicle(a.Get("vehicle"));
    v->mutable_parking()->set_k(static_cast<int>(a.Int("k", 5)));
  }
  for (const std::string& p : a.pos) {  // paths FROM_X,FROM_Y:TO_X,TO_Y
    const auto colon = p.find(':');
    if (colon == std::string::npos) throw UsageError("paths are X,Y:X,Y, got '" + p + "'");
    const auto [fx, fy] = ParsePair(p.substr(0, colon), "the start of '" + p + "'");
    const auto [tx, ty] = ParsePair(p.substr(colon + 1), "the goal of '" + p + "'");
    auto* path = v->add_paths();
    path->set_vehicle(a.Get("vehicle", "dump_truck"));
    path->mutable_start()->set_x(fx);
    path->mutable_start()->set_y(fy);
    path->mutable_goal()->set_x(tx);
    path->mutable_goal()->set_y(ty);
  }
  return RunExport(c, a, std::move(req));
}

int ExportNav2(const Client& c, const Args& a) {
  v1::ExportRequest req;
  auto* n = req.mutable_nav2();
  const std::string layer = a.Get("layer", "occupancy");
  if (layer == "occupancy") {
    n->set_layer(v1::NAV2_LAYER_OCCUPANCY);
  } else if (layer == "keepout") {
    n->set_layer(v1::NAV2_LAYER_KEEPOUT);
  } else if (layer == "speed") {
    n->set_layer(v1::NAV2_LAYER_SPEED);
  } else {
    throw UsageError("--layer: occupancy, keepout or speed, not '" + layer + "'");
  }
  n->set_vehicle(a.Get("vehicle"));
  n->set_inflated(a.Has("inflated"));
  if (a.Has("frame-origin")) {
    const auto [x, y] = a.Pair("frame-origin");
    n->mutable_frame_origin()->set_x(x);
    n->mutable_frame_origin()->set_y(y);
  }
  return RunExport(c, a, std::move(req));
}

std::vector<Flag> ExportFlags() {
  return {Optional("out", "DIR", "the folder the files are written to (default .)"),
          Optional("name", "STEM", "file name stem (default site<ID>_<layer>)"),
          Optional("flight", "ID", "DEM, ground, height, surface, detections: this flight "
                                   "(default the latest)")};
}

std::vector<Flag> WindowFlags() {
  return {Optional("cells", "ROW,COL,ROWS,COLS", "only these cells (row 0 north)"),
          Optional("bounds", "MINX,MINY,MAXX,MAXY", "only the cells this rectangle touches [m]")};
}

int Park(const Client& c, const Args& a) {
  v1::SuggestParkingRequest req;
  req.set_site_id(a.Int("site"));
  req.set_vehicle(a.Get("vehicle", "dump_truck"));
  req.set_k(static_cast<int>(a.Int("k", 3)));
  req.set_with_path(a.Has("with-path"));
  if (a.Has("target")) {
    const auto [x, y] = a.Pair("target");
    req.mutable_target()->set_x(x);
    req.mutable_target()->set_y(y);
  }
  return Unary(
      c, &v1::QueryService::Stub::SuggestParking, req, [&](const v1::SuggestParkingResponse& resp) {
        if (resp.suggestions().empty()) std::printf("no parking spot: %s\n", resp.reason().c_str());
        for (const auto& s : resp.suggestions()) {
          std::printf("park at (%.2f, %.2f) heading %.0f deg: score %.3f, potential %.2f - %s\n",
                      s.pose().x(), s.pose().y(), s.pose().yaw() * 180.0 / M_PI, s.score(),
                      s.potential(), s.reason().c_str());
        }
        if (resp.has_path()) PrintPath("path", resp.path());
      });
}

int Path(const Client& c, const Args& a) {
  v1::PlanPathRequest req;
  req.set_site_id(a.Int("site"));
  const auto [fx, fy] = a.Pair("from");
  const auto [tx, ty] = a.Pair("to");
  req.mutable_start()->set_x(fx);
  req.mutable_start()->set_y(fy);
  req.mutable_goal()->set_x(tx);
  req.mutable_goal()->set_y(ty);
  req.set_vehicle(a.Get("vehicle", "dump_truck"));
  req.set_semantic_weight(a.Num("semantic-weight", 1.0));
  req.set_compare_obstacle_only(a.Has("compare"));
  return Unary(c, &v1::QueryService::Stub::PlanPath, req, [&](const v1::PlanPathResponse& resp) {
    PrintPath("semantic path", resp.path());
    if (resp.has_obstacle_only()) PrintPath("obstacle-only path", resp.obstacle_only());
  });
}

int SparseMapImport(const Client& c, const Args& a) {
  v1::ImportSparseMapRequest req;
  req.set_site_id(a.Int("site"));
  req.set_map_file(ReadFile(a.Need("file")));
  return Unary(
      c, &v1::RelocalizationService::Stub::ImportSparseMap, req,
      [&](const v1::SparseMap& resp) { std::printf("imported %d nodes\n", resp.nodes_size()); });
}

int RelocEnd(const Client& c, const Args& a) {
  v1::EndRelocalizationRequest req;
  req.set_session_id(a.Need("session"));
  return Unary(c, &v1::RelocalizationService::Stub::EndRelocalization, req,
               [&](const v1::EndRelocalizationResponse&) { std::printf("ended\n"); });
}

// --- Model versions (docs/models.md) ---

void PrintModelVersion(const v1::ModelInfo& m) {
  std::printf("%s model %lld (site %lld): %s", m.active() ? "*" : " ",
              static_cast<long long>(m.model_id()), static_cast<long long>(m.site_id()),
              m.description().c_str());
  if (m.evaluation_size() > 0) std::printf("; held-out mean IoU %.3f", m.mean_iou());
  std::printf("\n");
}

void PrintReclassification(const v1::Reclassification& r) {
  std::string state = v1::ReclassificationState_Name(r.state());
  if (state.rfind("RECLASSIFICATION_STATE_", 0) == 0) state = state.substr(23);
  for (auto& ch : state) ch = static_cast<char>(std::tolower(static_cast<unsigned char>(ch)));
  std::printf("site %lld: re-classification with model %lld %s, %d of %d flights", 
              static_cast<long long>(r.site_id()), static_cast<long long>(r.model_id()),
              state.c_str(), r.flights_done(), r.flights_total());
  if (r.state() == v1::RECLASSIFICATION_STATE_DONE) std::printf(" in %.2f s", r.seconds());
  if (!r.error().empty()) std::printf(": %s", r.error().c_str());
  std::printf("\n");
}

int ModelList(const Client& c, const Args& a) {
  v1::ListModelsRequest req;
  req.set_site_id(a.Int("site"));
  return Unary(c, &v1::DetectionService::Stub::ListModels, req,
               [&](const v1::ListModelsResponse& resp) {
                 for (const auto& m : resp.models()) PrintModelVersion(m);
               });
}

int ModelActivate(const Client& c, const Args& a) {
  v1::ActivateModelRequest req;
  req.set_site_id(a.Int("site"));
  req.set_model_id(a.Int("model"));
  return Unary(c, &v1::DetectionService::Stub::ActivateModel, req, PrintModelVersion);
}

int ModelExport(const Client& c, const Args& a) {
  const std::string out = a.Need("out");
  v1::ExportModelRequest req;
  req.set_model_id(a.Int("model"));
  auto stub = v1::DetectionService::NewStub(c.channel());
  v1::ExportedModel resp;
  if (!Client::PrintError(stub->ExportModel(c.Ctx().get(), req, &resp))) return 1;
  std::ofstream file(out, std::ios::binary);
  file << resp.model();
  file.close();
  if (!file) throw UsageError("cannot write '" + out + "'");
  std::printf("model %lld (%zu bytes) written to %s\n",
              static_cast<long long>(resp.info().model_id()), resp.model().size(), out.c_str());
  return 0;
}

int ModelImport(const Client& c, const Args& a) {
  v1::ImportModelRequest req;
  req.set_site_id(a.Int("site"));
  req.set_model(ReadFile(a.Need("file")));
  req.set_description(a.Has("description") ? a.Get("description")
                                           : "imported from " + a.Get("file"));
  return Unary(c, &v1::DetectionService::Stub::ImportModel, req, PrintModelVersion);
}

int Reclassification(const Client& c, const Args& a) {
  v1::GetReclassificationRequest req;
  req.set_site_id(a.Int("site"));
  if (!a.Has("wait")) {
    return Unary(c, &v1::DetectionService::Stub::GetReclassification, req,
                 PrintReclassification);
  }
  // Polls until the job is neither queued nor running (the call's deadline bounds each poll).
  auto stub = v1::DetectionService::NewStub(c.channel());
  for (;;) {
    v1::Reclassification resp;
    const grpc::Status st = stub->GetReclassification(c.Ctx().get(), req, &resp);
    if (!st.ok() || (resp.state() != v1::RECLASSIFICATION_STATE_QUEUED &&
                     resp.state() != v1::RECLASSIFICATION_STATE_RUNNING)) {
      const int rc = c.Print(st, resp, [&] { PrintReclassification(resp); });
      return rc != 0 ? rc : resp.state() == v1::RECLASSIFICATION_STATE_FAILED ? 1 : 0;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(200));
  }
}

// GCC 12 warns about the fields a designated initializer leaves to their defaults, which is
// the point of designated initializers here.
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wmissing-field-initializers"
const std::vector<Command>& Commands() {
  static const std::vector<Command> table = [] {
    const Flag site = Required("site", "ID", "the site");
    const Flag flight = Required("flight", "ID", "the flight");
    const Flag session = Required("session", "S", "a session id from 'digmap reloc start'");
    auto with = [](std::vector<Flag> a, const std::vector<Flag>& b) {
      a.insert(a.end(), b.begin(), b.end());
      return a;
    };
    return std::vector<Command>{
        {.name = "health",
         .flags = {Optional("service", "NAME",
                            "a service name, e.g. digmap.v1.QueryService (default: the server)")},
         .summary = "the server's health: exit 0 when SERVING, 1 otherwise",
         .help = HealthHelp(),
         .run = Health,
         .default_timeout_s = 5},
        {.name = "info",
         .summary = "the server's version, uptime and data dir",
         .help = "Prints ServerInfo: version, uptime and the data dir.",
         .run = Info},
        {.name = "site create",
         .flags = {Required("name", "NAME", "the site's name"),
                   Required("origin", "X,Y", "world coordinates of the lower-left corner [m]"),
                   Optional("size-m", "W,H", "width and height [m] (or --rows and --cols)"),
                   Optional("rows", "R", "rows of cells (with --cols, instead of --size-m)"),
                   Optional("cols", "C", "columns of cells"),
                   Optional("cell", "M", "cell size [m] (default 0.25)"),
                   Optional("crs", "CRS", "projected CRS, EPSG code or WKT (default EPSG:6691)"),
                   Optional("entrance", "X,Y[,YAW]", "where vehicles enter [m, rad]")},
         .summary = "creates a site (a grid in a projected CRS)",
         .help = "Creates a site: a grid of --cell m cells from --origin (the lower-left "
                 "corner), sized by --size-m W,H or by --rows and --cols.",
         .run = SiteCreate},
        {.name = "site list",
         .summary = "lists the sites",
         .help = "Lists every site.",
         .run = SiteList},
        {.name = "site get",
         .args = "ID",
         .min_pos = 1,
         .max_pos = 1,
         .summary = "one site",
         .help = "Prints the site with id ID.",
         .run = SiteGet},
        {.name = "site delete",
         .args = "ID",
         .min_pos = 1,
         .max_pos = 1,
         .summary = "deletes a site and its flights",
         .help = "Deletes the site with id ID, its flights and their results.",
         .run = SiteDelete},
        {.name = "upload",
         .flags = {site, Required("file", "FILE", "a DEM GeoTIFF or a point cloud (PCD, PLY, LAS)"),
                   Required("time", "ISO", "capture time, ISO 8601, e.g. 2026-04-01T10:00:00Z"),
                   Optional("format", "FMT",
                            "geotiff|pcd|ply|las (default: from the file's extension)"),
                   Optional("ortho", "FILE", "the flight's RGB orthophoto GeoTIFF"),
                   Switch("no-progress", "no progress on stderr")},
         .summary = "uploads a flight and waits until it is processed",
         .help = "Streams a flight's file (and its orthophoto) in 1 MiB chunks and waits until "
                 "the flight is processed, stored and fused into the site's map. A repeated "
                 "upload of the same bytes answers with the stored flight. Progress goes to "
                 "stderr: on a terminal a bar while sending (bytes/s, ETA) and one for the "
                 "server's processing stages, each ending at 100%; otherwise plain lines.",
         .run = Upload},
        {.name = "flights",
         .flags = {site},
         .summary = "lists a site's flights",
         .help = "Lists the flights of a site, oldest first.",
         .run = BySite(&v1::FlightService::Stub::ListFlights, PrintFlights)},
        {.name = "flight get",
         .args = "ID",
         .min_pos = 1,
         .max_pos = 1,
         .summary = "one flight",
         .help = "Prints the flight with id ID.",
         .run = FlightGet},
        {.name = "flight delete",
         .args = "ID",
         .min_pos = 1,
         .max_pos = 1,
         .summary = "deletes a flight",
         .help = "Deletes the flight with id ID and its results; the site's map is fused "
                 "again.",
         .run = FlightDelete},
        {.name = "detections",
         .flags = {flight, Optional("class", "CLASS", "only this class, e.g. dump_truck"),
                   Optional("min-confidence", "P",
                            "only detections at least this confident [0, 1]")},
         .summary = "a flight's detections",
         .help = "Lists the objects detected on a flight.",
         .run = Detections},
        {.name = "label",
         .args = "DET=CLASS ...",
         .min_pos = 1,
         .max_pos = kAny,
         .flags = {flight},
         .summary = "labels detections (training data)",
         .help = "Sets the true class of detections of a flight, e.g. 'digmap label --flight 3 "
                 "12=dump_truck 14=noise'.",
         .run = Label},
        {.name = "label-area",
         .args = "[X,Y;X,Y;...]",
         .min_pos = 0,
         .max_pos = 1,
         .flags = {flight, Required("class", "CLASS", "the object's class, e.g. dump_truck"),
                   Optional("box", "CX,CY,L,W,YAW", "the area as an oriented box [m, rad]")},
         .summary = "labels an area of a flight as one object (training data)",
         .help = "Labels an object the detector missed, merged or split: the flight's cells "
                 "inside the polygon (world coordinates, 3 to 256 vertices) or box that stand "
                 "more than 0.5 m above its ground become one training object of CLASS, "
                 "replacing the detections with more than half of their cells in it, e.g. "
                 "'digmap label-area --flight 3 --class dump_truck "
                 "\"381020,3951010;381028,3951010;381028,3951013\"'.",
         .run = LabelArea},
        {.name = "label-next",
         .flags = {Optional("flight", "ID", "this flight's detections"),
                   Optional("site", "ID", "every flight of the site"),
                   Optional("limit", "N", "at most N (default 20, at most 1000)")},
         .summary = "what to label next: unlabelled detections, most uncertain first",
         .help = "Ranks the unlabelled detections of a flight (or of every flight of a site) "
                 "by the uncertainty of their class: the margin between the two most voted "
                 "classes (smallest first), then the disagreement of the trees (vote entropy), "
                 "with the expected gain of labelling each (1 - its top share), e.g. "
                 "'digmap label-next --flight 3 --limit 10'.",
         .run = LabelNext},
        {.name = "train",
         .flags = {site, Optional("with-sites", "ID,ID",
                                  "also learn from every labelled flight of these sites")},
         .summary = "trains the site's classifier on its labels",
         .help = "Trains the site's object classifier on its labelled detections and area "
                 "labels, makes it active (the stored flights follow in the background) and "
                 "prints its report: per class IoU and accuracy on held-out labelled flights, "
                 "support and label counts, a warning per class with fewer than 10 labels, "
                 "and the confusion matrix. --with-sites adds other sites' labelled flights "
                 "to the training (never held out: the score stays this site's).",
         .run = Train},
        {.name = "model",
         .flags = {site},
         .summary = "the site's classifier",
         .help = "Prints the classifier the site uses.",
         .run = BySite(&v1::DetectionService::Stub::GetModelInfo, PrintModel)},
        {.name = "model list",
         .flags = {site},
         .summary = "the site's model versions (* = active)",
         .help = "Lists the site's trained and imported models and the default ones, with "
                 "the held-out score each training measured.",
         .run = ModelList},
        {.name = "model activate",
         .flags = {site, Required("model", "ID", "a model of the site, or a default one")},
         .summary = "makes a model version the site's (activate, roll back)",
         .help = "Makes the model active; the site's stored flights are re-classified with "
                 "it in the background ('digmap reclassification --site ID --wait').",
         .run = ModelActivate},
        {.name = "model export",
         .flags = {Required("model", "ID", "the model"),
                   Required("out", "FILE", "where to write the model file")},
         .summary = "writes a model file",
         .help = "Writes the model's file (to import on another site or server).",
         .run = ModelExport},
        {.name = "model import",
         .flags = {site, Required("file", "FILE", "a model file ('digmap model export')"),
                   Optional("description", "TEXT", "what it is (default: the file name)")},
         .summary = "makes a model file the site's model",
         .help = "Validates the file, stores it as the site's newest model and makes it active; "
                 "the stored flights are re-classified in the background.",
         .run = ModelImport},
        {.name = "reclassification",
         .flags = {site, Switch("wait", "until the job is done (exit 1 when it failed)")},
         .summary = "the background re-classification after a model change",
         .help = "Prints the site's re-classification job: model, state, flights done.",
         .run = Reclassification,
         .default_timeout_s = 30},
        {.name = "surface label",
         .args = "[CLASS=X,Y;X,Y;X,Y ...]",
         .max_pos = kAny,
         .flags = {flight,
                   Optional("raster", "FILE", "one class byte per site cell (255 = unlabelled)")},
         .summary = "labels surface classes on a flight's orthophoto",
         .help = "Replaces the flight's surface labels: polygons in site coordinates per class "
                 "(e.g. road=381010,3951040;381060,3951040;381060,3951046), or a class raster.",
         .run = SurfaceLabel},
        {.name = "surface train",
         .flags = {site},
         .summary = "trains the site's surface model",
         .help = "Trains the site's own surface model from the labelled flights; re-classifies "
                 "the latest flight with it.",
         .run = BySite(&v1::SurfaceService::Stub::TrainSurfaceClassifier, PrintSurfaceModel)},
        {.name = "surface model",
         .flags = {site},
         .summary = "the site's surface model",
         .help = "Prints the surface model the site uses (default or site).",
         .run = BySite(&v1::SurfaceService::Stub::GetSurfaceModelInfo, PrintSurfaceModel)},
        {.name = "map",
         .flags = with({site}, FusionFlags()),
         .summary = "the fused semantic map's regions",
         .help = "Fuses the site's days and prints the regions of each class.",
         .run = Map},
        {.name = "render",
         .flags = with({site, Required("out", "FILE.png", "the PNG to write"),
                        Switch("detections", "draw the latest flight's detections")},
                       FusionFlags()),
         .summary = "renders the semantic map as a PNG",
         .help = "Writes the site's semantic map as a PNG: the latest DEM as a hillshade, each "
                 "class's usual area in its colour, a legend, and on request the latest "
                 "detections. With --json prints what was written (path, size, what was "
                 "drawn).",
         .run = Render},
        {.name = "backup",
         .summary = "an online, checked copy of the server's store",
         .help = "Copies the server's store while it serves (SQLite's backup API) into "
                 "<data-dir>/backups/digmap-<UTC time>.db on the server, checks the copy "
                 "(quick_check, row counts) and keeps the newest backup_keep copies. Restore: "
                 "stop digmapd, put the copy as <data-dir>/digmap.db (no -wal/-shm files "
                 "next to it), start digmapd.",
         .run = Backup},
        {.name = "export raster",
         .flags = with(with({site, Required("layer", "LAYER",
                                            "dem, ground, height (above ground), field, "
                                            "costmap or surface (classes)"),
                             Optional("class", "CLASS", "field: one class (default all, a band "
                                                        "each)"),
                             Optional("vehicle", "NAME", "costmap: the vehicle profile "
                                                         "(default dump_truck)"),
                             Switch("obstacle-only", "costmap: plain costs (1 or inf)"),
                             Switch("cog", "a Cloud-Optimized GeoTIFF"),
                             Optional("compress", "C", "NONE, DEFLATE (default), LZW, ZSTD")},
                            with(ExportFlags(), WindowFlags())),
                       FusionFlags()),
         .summary = "a raster layer as a GeoTIFF / COG",
         .help = "Writes a raster layer of the site as a Float32 GeoTIFF with the site CRS and "
                 "NaN nodata (a COG with --cog): the flight's DEM, ground, height above ground "
                 "or surface classes, the fused field of one class or all, or a vehicle's "
                 "planning costmap (inf: lethal). E.g.\n"
                 "  digmap export raster --site 1 --layer dem --cog --out exports",
         .run = ExportRaster},
        {.name = "export vector",
         .args = "[X,Y:X,Y ...]",
         .max_pos = 10,
         .flags = with(with({site, Optional("format", "F", "gpkg (default, site CRS) or geojson "
                                                          "(WGS 84, one layer)"),
                             Optional("layers", "L,L", "detections, detection_boxes, regions, "
                                                       "parking_poses, parking_footprints, "
                                                       "paths, map_nodes, road_nodes (default "
                                                       "all)"),
                             Optional("vehicle", "NAME", "parking and paths: the vehicle "
                                                         "profile (default dump_truck)"),
                             Optional("k", "N", "parking: how many suggestions (default 5)")},
                            ExportFlags()),
                       FusionFlags()),
         .summary = "detections, regions, parking, paths, map nodes as GeoPackage / GeoJSON",
         .help = "Writes the site's vector layers: the flight's detections (footprints and "
                 "oriented boxes), the fused regions (valid polygons with holes), parking "
                 "suggestions from the entrance, the paths given as START:GOAL arguments, and "
                 "the sparse map's nodes. E.g.\n"
                 "  digmap export vector --site 1 --out exports 381020,3951010:381150,3951100\n"
                 "  digmap export vector --site 1 --format geojson --layers regions",
         .run = ExportVector},
        {.name = "export nav2",
         .flags = with(with({site, Optional("layer", "L", "occupancy (default), keepout or speed"),
                             Optional("vehicle", "NAME", "occupancy: the vehicle profile "
                                                         "(default dump_truck)"),
                             Switch("inflated", "occupancy: every lethal cell, not only "
                                                "obstacles"),
                             Optional("frame-origin", "X,Y", "the site point at (0, 0) of the "
                                                             "robot's map frame")},
                            with(ExportFlags(), WindowFlags())),
                       FusionFlags()),
         .summary = "nav2 map_server YAML + PGM, keepout and speed filter masks",
         .help = "Writes a nav2 map_server map (YAML + PGM) of the latest flight's obstacles, "
                 "or a KeepoutFilter / SpeedFilter mask from the fused fields with the "
                 "costmap_filter_info_server parameters. E.g.\n"
                 "  digmap export nav2 --site 1 --layer keepout --out nav2",
         .run = ExportNav2},
        {.name = "park",
         .flags = {site, Optional("vehicle", "CLASS", "the vehicle class (default dump_truck)"),
                   Optional("k", "N", "how many suggestions (default 3)"),
                   Optional("target", "X,Y", "prefer spots near this point"),
                   Switch("with-path", "also the path from the entrance to the best spot")},
         .summary = "parking suggestions for a vehicle class",
         .help = "Suggests where a vehicle should park, best first, with the reasons.",
         .run = Park},
        {.name = "path",
         .flags = {site, Required("from", "X,Y", "start [m]"), Required("to", "X,Y", "goal [m]"),
                   Optional("vehicle", "CLASS", "the vehicle class (default dump_truck)"),
                   Optional("semantic-weight", "W", "weight of the semantic layer (default 1)"),
                   Switch("compare", "also the obstacle-only path")},
         .summary = "a path that avoids frequently occupied areas",
         .help = "Plans a path for a vehicle on the semantic costmap (A*).",
         .run = Path},
        {.name = "sparse-map get",
         .flags = {site},
         .summary = "the site's sparse map nodes",
         .help = "Lists the nodes of the site's sparse semantic map.",
         .run = BySite(&v1::RelocalizationService::Stub::GetSparseMap, PrintSparseMap)},
        {.name = "sparse-map export",
         .flags = {site},
         .summary = "the sparse map in the paper's text format",
         .help = "Prints the site's sparse map as 'Category, x, y: d1, ..., dn' lines.",
         .run = BySite(&v1::RelocalizationService::Stub::ExportSparseMap, PrintMapFile)},
        {.name = "sparse-map import",
         .flags = {site, Required("file", "FILE", "a map file in the paper's text format")},
         .summary = "replaces the site's sparse map",
         .help = "Imports a sparse map file for the site.",
         .run = SparseMapImport},
        {.name = "reloc start",
         .flags = {site},
         .summary = "starts a relocalization session",
         .help = "Starts a relocalization session on the site's sparse map; prints its id.",
         .run = BySite(&v1::RelocalizationService::Stub::StartRelocalization, PrintSession)},
        {.name = "reloc observe",
         .flags = {session, Optional("left", "CAT:D", "landmark seen on the left at D m"),
                   Optional("right", "CAT:D", "landmark seen on the right at D m"),
                   Optional("odom", "F[,L[,YAW]]", "motion since the last step [m, m, rad]"),
                   Optional("site", "ID",
                            "the session's site, whose sparse map's categories are checked "
                            "(default: the site the session id names)")},
         .summary = "one relocalization step",
         .help = "Feeds one observation to a session and prints its best candidate. A category "
                 "the site's sparse map lacks is rejected, with the list of the map's "
                 "categories.",
         .run = Observe},
        {.name = "reloc observe-stream",
         .alias = "observe-stream",
         .flags = {Optional("session", "S", "a session id (or --site to run a session of its own)"),
                   Optional("site", "ID",
                            "the site: starts a session, and ends it afterwards, when --session "
                            "is not given; checks the categories against its sparse map"),
                   Optional("file", "CSV", "the observations (default - = stdin)"),
                   Switch("until-converged", "stop at the first converged step")},
         .summary = "relocalization steps on one stream (ObserveStream)",
         .help = "Streams observations from a CSV file (header: left_category, left_distance, "
                 "right_category, right_distance, odom_forward, odom_left, odom_yaw; other "
                 "columns are ignored, so digmap-sim's drive.csv works as is) over one "
                 "ObserveStream call and prints one line per step (--json: one JSON object "
                 "per line). A category the site's sparse map lacks is rejected before "
                 "anything is sent.",
         .run = ObserveStream},
        {.name = "reloc end",
         .flags = {session},
         .summary = "ends a relocalization session",
         .help = "Ends a relocalization session.",
         .run = RelocEnd},
    };
  }();
  return table;
}
#pragma GCC diagnostic pop

const Command* FindCommand(const std::string& name) {
  for (const auto& c : Commands()) {
    if (c.name == name || (!c.alias.empty() && c.alias == name)) return &c;
  }
  return nullptr;
}

// The commands whose first word is `group` ("site" -> site create, site list, ...).
std::vector<const Command*> GroupOf(const std::string& group) {
  std::vector<const Command*> out;
  for (const auto& c : Commands()) {
    if (c.name.rfind(group + " ", 0) == 0) out.push_back(&c);
  }
  return out;
}

std::string CommandList(const std::vector<const Command*>& commands) {
  std::string out;
  for (const Command* c : commands) {
    std::string name = "  " + c->name;
    name.resize(std::max<std::size_t>(name.size() + 2, 25), ' ');
    absl::StrAppend(&out, name, c->summary, c->alias.empty() ? "" : " (also: " + c->alias + ")",
                    "\n");
  }
  return out;
}

std::string Usage() {
  std::vector<const Command*> all;
  for (const auto& c : Commands()) all.push_back(&c);
  return absl::StrCat(
      "usage: digmap [--server HOST:PORT] [--token TOKEN] [--ca FILE] [--json] [--timeout S]\n"
      "              COMMAND [ARGS]\n"
      "       digmap help COMMAND    (or: digmap COMMAND --help)\n\ncommands:\n",
      CommandList(all), "\nglobal flags (before or after the command):\n", FlagLines(GlobalFlags()),
      "\nexit status: 0 ok, 1 the server answered an error, 2 a usage error\n");
}

std::string GroupHelp(const std::string& group) {
  return absl::StrCat("usage: digmap ", group, " SUBCOMMAND ...\n\n", CommandList(GroupOf(group)),
                      "\nRun 'digmap help ", group, " SUBCOMMAND' for its flags.\n");
}

std::string CommandHelp(const Command& c) {
  std::string out = absl::StrCat("usage: ", Wrap(Synopsis(c), 7 + c.name.size() + 8, 7), "\n");
  if (!c.alias.empty()) absl::StrAppend(&out, "   or: digmap ", c.alias, " ...\n");
  absl::StrAppend(&out, "\n", Wrap(c.help, 0), "\n");
  if (!c.flags.empty()) absl::StrAppend(&out, "\nflags:\n", FlagLines(c.flags));
  absl::StrAppend(&out, "\nglobal flags: --server HOST:PORT, --json, --timeout S (default ",
                  static_cast<int>(c.default_timeout_s), "), --help\n");
  return out;
}

// The command named by words[first..] (two words before one), and how many words it took.
std::pair<const Command*, std::size_t> Resolve(const std::vector<std::string>& words,
                                               std::size_t first) {
  if (first + 1 < words.size() && words[first + 1].rfind("-", 0) != 0) {
    if (const Command* c = FindCommand(words[first] + " " + words[first + 1])) return {c, 2};
  }
  return {FindCommand(words[first]), 1};
}

// `digmap help [WORDS]` and `digmap GROUP --help`: prints to stdout, returns 0; unknown: 2.
int Help(const std::vector<std::string>& words) {
  if (words.empty()) {
    std::fputs(Usage().c_str(), stdout);
    return 0;
  }
  const auto [cmd, used] = Resolve(words, 0);
  if (cmd != nullptr && used == words.size()) {
    std::fputs(CommandHelp(*cmd).c_str(), stdout);
    return 0;
  }
  if (words.size() == 1 && !GroupOf(words[0]).empty()) {
    std::fputs(GroupHelp(words[0]).c_str(), stdout);
    return 0;
  }
  std::fprintf(stderr, "digmap: unknown command '%s' (see 'digmap help')\n",
               absl::StrJoin(words, " ").c_str());
  return 2;
}

int Run(const std::vector<std::string>& argv) {
  Args global;
  const std::size_t i = ParseInto(argv, 0, {}, true, global);
  if (i >= argv.size()) {
    if (global.Has("help")) return Help({});
    std::fputs(Usage().c_str(), stderr);
    return 2;
  }
  const auto from = [&](std::size_t k) {
    return std::vector<std::string>(argv.begin() + static_cast<std::ptrdiff_t>(k), argv.end());
  };
  if (argv[i] == "help") return Help(from(i + 1));
  if (global.Has("help")) return Help(from(i));

  const auto [cmd, used] = Resolve(argv, i);
  if (cmd == nullptr) {
    const std::string group = argv[i];
    const auto members = GroupOf(group);
    if (members.empty()) {
      std::fprintf(stderr, "digmap: unknown command '%s' (see 'digmap help')\n", group.c_str());
      return 2;
    }
    const bool has_sub = i + 1 < argv.size() && argv[i + 1].rfind("-", 0) != 0;
    const bool wants_help =
        std::any_of(argv.begin() + static_cast<std::ptrdiff_t>(i) + 1, argv.end(),
                    [](const std::string& s) { return s == "--help" || s == "-h"; });
    if (!has_sub && wants_help) return Help({group});
    std::fprintf(
        stderr, "digmap: %s '%s'\n\n%s", has_sub ? "unknown command" : "missing a subcommand after",
        has_sub ? (group + " " + argv[i + 1]).c_str() : group.c_str(), GroupHelp(group).c_str());
    return 2;
  }
  try {
    Args a = global;
    ParseInto(argv, i + used, cmd->flags, false, a);
    if (a.Has("help")) {
      std::fputs(CommandHelp(*cmd).c_str(), stdout);
      return 0;
    }
    for (const auto& f : cmd->flags) {
      if (f.required && !a.Has(f.name)) {
        throw UsageError("missing required flag --" + f.name + " " + f.value);
      }
    }
    if (a.pos.size() < cmd->min_pos) {
      throw UsageError(absl::StrCat("missing ", cmd->args.empty() ? "an argument" : cmd->args));
    }
    if (cmd->max_pos != kAny && a.pos.size() > cmd->max_pos) {
      throw UsageError("unexpected argument '" + a.pos[cmd->max_pos] + "'");
    }
    const Client client(a, cmd->default_timeout_s);
    return cmd->run(client, a);
  } catch (const UsageError& e) {
    throw UsageError(
        absl::StrCat(cmd->name, ": ", e.what(), " (see 'digmap ", cmd->name, " --help')"));
  }
}

}  // namespace

int main(int argc, char** argv) {
  try {
    return Run(std::vector<std::string>(argv + 1, argv + argc));
  } catch (const std::exception& e) {
    std::fprintf(stderr, "digmap: %s\n", e.what());
    return 2;
  }
}
