// Tests for digmapd's config file and flag parsing.
#include "server/config.h"

#include <cstdio>
#include <fstream>

#include <gtest/gtest.h>

namespace digmap::server {
namespace {

std::string WriteTemp(const std::string& text) {
  char name[] = "/tmp/digmap_config_XXXXXX";
  const int fd = mkstemp(name);
  EXPECT_GE(fd, 0);
  close(fd);
  std::ofstream(name) << text;
  return name;
}

TEST(ServerConfigTest, DefaultsAreValid) { EXPECT_TRUE(ServerConfig{}.Validate().ok()); }

TEST(ServerConfigTest, FileThenFlagsOverride) {
  const auto path = WriteTemp(
      "# sample\nlisten_address = 0.0.0.0:6000\ndata-dir = \"/var/lib/digmap\"\n"
      "workers = 3  # inline comment\n");
  auto c = ParseCommandLine({"--config", path, "--workers=5"});
  ASSERT_TRUE(c.ok()) << c.status();
  EXPECT_EQ(c->listen_address, "0.0.0.0:6000");
  EXPECT_EQ(c->data_dir, "/var/lib/digmap");
  EXPECT_EQ(c->workers, 5);
  std::remove(path.c_str());
}

TEST(ServerConfigTest, BadFileNamesLine) {
  const auto path = WriteTemp("workers = 2\nthis line has no equals\n");
  auto c = LoadConfigFile(path);
  ASSERT_FALSE(c.ok());
  EXPECT_EQ(c.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_NE(c.status().message().find(":2:"), std::string_view::npos) << c.status();
  std::remove(path.c_str());
}

TEST(ServerConfigTest, RejectsUnknownAndInvalid) {
  EXPECT_EQ(ParseCommandLine({"--colour=blue"}).status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_FALSE(ParseCommandLine({"--workers=abc"}).ok());
  EXPECT_FALSE(ParseCommandLine({"--workers=0"}).ok());
  EXPECT_FALSE(ParseCommandLine({"--log-level=loud"}).ok());
  EXPECT_FALSE(ParseCommandLine({"--listen=nocolon"}).ok());
  EXPECT_FALSE(ParseCommandLine({"--listen"}).ok());
  EXPECT_EQ(LoadConfigFile("/nonexistent/digmap.conf").status().code(), absl::StatusCode::kNotFound);
}

TEST(ServerConfigTest, MaxRssMbIsOffByDefaultAndNotNegative) {
  EXPECT_EQ(ServerConfig{}.max_rss_mb, 0);
  auto c = ParseCommandLine({"--max-rss-mb", "2048"});
  ASSERT_TRUE(c.ok()) << c.status();
  EXPECT_EQ(c->max_rss_mb, 2048);
  EXPECT_FALSE(ParseCommandLine({"--max-rss-mb=-1"}).ok());
  EXPECT_FALSE(ParseCommandLine({"--max-rss-mb=lots"}).ok());
}

TEST(ServerConfigTest, AccessSettings) {
  auto c = ParseCommandLine({"--auth", "ON", "--tls-cert", "/c.pem", "--tls-key", "/k.pem",
                             "--tls-client-ca=/ca.pem", "--trusted-network", "yes"});
  ASSERT_TRUE(c.ok()) << c.status();
  EXPECT_EQ(c->auth, "on");
  EXPECT_EQ(c->tls_cert, "/c.pem");
  EXPECT_EQ(c->tls_key, "/k.pem");
  EXPECT_EQ(c->tls_client_ca, "/ca.pem");
  EXPECT_TRUE(c->trusted_network);
  EXPECT_EQ(ServerConfig{}.auth, "auto");
  EXPECT_FALSE(ServerConfig{}.trusted_network);
  EXPECT_FALSE(ParseCommandLine({"--auth=maybe"}).ok());
  EXPECT_FALSE(ParseCommandLine({"--trusted-network=perhaps"}).ok());
  EXPECT_FALSE(ParseCommandLine({"--tls-cert=/c.pem"}).ok());        // without the key
  EXPECT_FALSE(ParseCommandLine({"--tls-client-ca=/ca.pem"}).ok());  // mTLS without TLS
}

TEST(ServerConfigTest, HelpIsCancelledWithUsage) {
  auto c = ParseCommandLine({"--help"});
  EXPECT_EQ(c.status().code(), absl::StatusCode::kCancelled);
  EXPECT_NE(c.status().message().find("usage: digmapd"), std::string_view::npos);
}

}  // namespace
}  // namespace digmap::server
