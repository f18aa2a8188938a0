// TLS and mTLS against the real daemon, with certificates made at test time by the openssl
// command; and the plaintext rule: loopback only unless the network is declared trusted.
#include <grpcpp/grpcpp.h>
#include <gtest/gtest.h>

#include <string>

#include "digmap/v1/site.grpc.pb.h"
#include "tests/server/daemon_process.h"

namespace digmap::server {
namespace {

std::string ReadFile(const std::string& path) {
  std::ifstream in(path);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

// A CA, a server certificate for 127.0.0.1 / localhost and a client certificate, both
// signed by the CA, in a fresh directory.
class Certificates {
 public:
  Certificates() {
    char tmpl[] = "/tmp/digmap_tls_XXXXXX";
    dir_ = mkdtemp(tmpl);
    const std::string d = dir_;
    const std::string script =
        "set -e; cd " + d +
        ";"
        "openssl req -x509 -newkey rsa:2048 -nodes -keyout ca.key -out ca.pem -days 2 "
        "  -subj /CN=digmap-test-ca 2>/dev/null;"
        "printf 'subjectAltName=DNS:localhost,IP:127.0.0.1\\n' > server.ext;"
        "openssl req -newkey rsa:2048 -nodes -keyout server.key -out server.csr "
        "  -subj /CN=localhost 2>/dev/null;"
        "openssl x509 -req -in server.csr -CA ca.pem -CAkey ca.key -CAcreateserial "
        "  -out server.pem -days 2 -extfile server.ext 2>/dev/null;"
        "openssl req -newkey rsa:2048 -nodes -keyout client.key -out client.csr "
        "  -subj /CN=truck-12 2>/dev/null;"
        "openssl x509 -req -in client.csr -CA ca.pem -CAkey ca.key -CAcreateserial "
        "  -out client.pem -days 2 2>/dev/null";
    ok_ = RunCommand("sh -c \"" + script + "\"").status == 0;
  }
  ~Certificates() {
    std::error_code ec;
    std::filesystem::remove_all(dir_, ec);
  }
  [[nodiscard]] bool ok() const { return ok_; }
  [[nodiscard]] std::string path(const std::string& name) const { return dir_ + "/" + name; }

 private:
  std::string dir_;
  bool ok_ = false;
};

// Trusts `certs`' CA; presents the client certificate of `client` (null: none).
std::shared_ptr<grpc::Channel> TlsChannel(const std::string& address, const Certificates& certs,
                                          const Certificates* client) {
  grpc::SslCredentialsOptions tls;
  tls.pem_root_certs = ReadFile(certs.path("ca.pem"));
  if (client != nullptr) {
    tls.pem_cert_chain = ReadFile(client->path("client.pem"));
    tls.pem_private_key = ReadFile(client->path("client.key"));
  }
  return grpc::CreateChannel(address, grpc::SslCredentials(tls));
}

// A call that needs the connection: CreateSite would need a token, ListSites has none to
// hide on a fresh server.
grpc::Status ListSites(const std::shared_ptr<grpc::Channel>& channel) {
  digmap::v1::ListSitesResponse resp;
  auto ctx = DeadlineContext(5);
  return digmap::v1::SiteService::NewStub(channel)->ListSites(ctx.get(), {}, &resp);
}

TEST(TlsTest, ServesTlsAndRefusesPlaintextClients) {
  Certificates certs;
  ASSERT_TRUE(certs.ok()) << "openssl failed";
  DaemonProcess d(DIGMAPD_PATH,
                  {"--tls-cert", certs.path("server.pem"), "--tls-key", certs.path("server.key")});
  ASSERT_TRUE(d.Start()) << d.log();
  auto tls = TlsChannel(d.address(), certs, nullptr);
  EXPECT_EQ(HealthCheck(tls, ""), "SERVING");
  EXPECT_TRUE(ListSites(tls).ok());
  auto plain = grpc::CreateChannel(d.address(), grpc::InsecureChannelCredentials());
  EXPECT_EQ(ListSites(plain).error_code(), grpc::StatusCode::UNAVAILABLE);
  EXPECT_NE(d.log().find("TLS; auth off"), std::string::npos) << d.log();
}

TEST(TlsTest, MutualTlsNeedsAClientCertificateFromTheCa) {
  Certificates certs;
  ASSERT_TRUE(certs.ok()) << "openssl failed";
  DaemonProcess d(DIGMAPD_PATH,
                  {"--tls-cert", certs.path("server.pem"), "--tls-key", certs.path("server.key"),
                   "--tls-client-ca", certs.path("ca.pem")});
  ASSERT_TRUE(d.Start()) << d.log();
  EXPECT_TRUE(ListSites(TlsChannel(d.address(), certs, &certs)).ok());
  EXPECT_NE(ListSites(TlsChannel(d.address(), certs, nullptr)).error_code(), grpc::StatusCode::OK);
  // A client certificate of another CA is refused too.
  Certificates other;
  ASSERT_TRUE(other.ok());
  EXPECT_NE(ListSites(TlsChannel(d.address(), certs, &other)).error_code(), grpc::StatusCode::OK);
}

TEST(TlsTest, APlaintextNonLoopbackBindIsRefusedUnlessTrusted) {
  {
    DaemonProcess d(DIGMAPD_PATH, {"--listen", "0.0.0.0:0"});
    EXPECT_EQ(d.RunToExit(), 1) << d.log();
    EXPECT_NE(d.log().find("refusing to listen on '0.0.0.0:0' in plaintext"), std::string::npos)
        << d.log();
  }
  {
    DaemonProcess d(DIGMAPD_PATH, {"--listen", "[::]:0"});
    EXPECT_EQ(d.RunToExit(), 1) << d.log();
  }
  {
    DaemonProcess d(DIGMAPD_PATH, {"--listen", "0.0.0.0:0", "--trusted-network", "true"});
    ASSERT_TRUE(d.Start()) << d.log();
    EXPECT_EQ(HealthCheck(grpc::CreateChannel(d.address(), grpc::InsecureChannelCredentials()), ""),
              "SERVING");
    EXPECT_NE(d.log().find("auth is off on '0.0.0.0:0'"), std::string::npos) << d.log();
  }
  Certificates certs;
  ASSERT_TRUE(certs.ok());
  DaemonProcess d(DIGMAPD_PATH, {"--listen", "0.0.0.0:0", "--tls-cert", certs.path("server.pem"),
                                 "--tls-key", certs.path("server.key")});
  ASSERT_TRUE(d.Start()) << d.log();
  EXPECT_EQ(HealthCheck(TlsChannel(d.address(), certs, nullptr), ""), "SERVING");
}

}  // namespace
}  // namespace digmap::server
