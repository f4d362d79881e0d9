// The DDS Security identity as the daemon and the clients take it
// (idl/handeye_dds.hpp): DIR/NAME, its files, and the command partition
// that names it to the daemon.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include "handeye_dds.hpp"

namespace handeye::ddsmodel {
namespace {

TEST(DdsIdentity, DirAndNameFromThePath) {
  Identity id;
  std::string why;
  ASSERT_TRUE(parse_identity("/etc/handeye/dds/alice", id, why)) << why;
  EXPECT_EQ(id.dir, "/etc/handeye/dds");
  EXPECT_EQ(id.name, "alice");
  ASSERT_TRUE(parse_identity("dds/bob/", id, why)) << why;
  EXPECT_EQ(id.dir, "dds");
  EXPECT_EQ(id.name, "bob");
  ASSERT_TRUE(parse_identity("carol", id, why));
  EXPECT_EQ(id.dir, ".");
  ASSERT_TRUE(parse_identity("/dave", id, why));
  EXPECT_EQ(id.dir, "/");
}

TEST(DdsIdentity, ANameThatCouldWidenAPartitionOrASubjectIsRefused) {
  Identity id;
  std::string why;
  for (const char* bad : {"", "/", "dds/a*", "dds/a,O=x", "dds/a b", "dds/a.b", "dds/..",
                          "dds/0123456789012345678901234567890123456789012345678"}) {
    EXPECT_FALSE(parse_identity(bad, id, why)) << bad;
    EXPECT_NE(why.find("is not DIR/NAME"), std::string::npos) << why;
    EXPECT_TRUE(id.empty());
  }
}

TEST(DdsIdentity, TheFirstMissingFileIsNamed) {
  const auto dir = std::filesystem::temp_directory_path() / ("dds-identity-" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir / "alice");
  const Identity id{dir.string(), "alice"};
  std::string why;
#ifdef HANDEYE_DDS_SECURITY_PLUGINS
  EXPECT_FALSE(check_identity(id, why));
  EXPECT_NE(why.find((dir / "ca.pem").string()), std::string::npos) << why;
  for (const char* f : {"ca.pem", "governance.p7s", "alice/cert.pem", "alice/key.pem"})
    std::ofstream(dir / f) << "x";
  EXPECT_FALSE(check_identity(id, why));
  EXPECT_NE(why.find((dir / "alice/permissions.p7s").string()), std::string::npos) << why;
  std::ofstream(dir / "alice/permissions.p7s") << "x";
  EXPECT_TRUE(check_identity(id, why)) << why;
#else
  EXPECT_FALSE(check_identity(id, why));
  EXPECT_NE(why.find("no DDS Security plugins"), std::string::npos);
#endif
  std::filesystem::remove_all(dir);
}

TEST(DdsIdentity, CommandsGoInTheIdentitysOwnPartition) {
  EXPECT_EQ(command_partition("handeye", Identity{}), "handeye");
  EXPECT_EQ(command_partition("handeye", Identity{"/d", "alice"}), "handeye.client.alice");
  EXPECT_EQ(client_partition_prefix("handeye") + "*", "handeye.client.*");
}

TEST(DdsIdentity, NoSecurityPropertiesWithoutAnIdentity) {
  dds_qos_t* q = dds_create_qos();
  set_security(q, Identity{});
  char* v = nullptr;
  EXPECT_FALSE(dds_qget_prop(q, "dds.sec.auth.library.path", &v));
  set_security(q, Identity{"/d", "alice"});
#ifdef HANDEYE_DDS_SECURITY_PLUGINS
  ASSERT_TRUE(dds_qget_prop(q, "dds.sec.auth.identity_certificate", &v));
  EXPECT_STREQ(v, "file:/d/alice/cert.pem");
  dds_free(v);
  ASSERT_TRUE(dds_qget_prop(q, "dds.sec.access.governance", &v));
  EXPECT_STREQ(v, "file:/d/governance.p7s");
  dds_free(v);
#endif
  dds_delete_qos(q);
}

}  // namespace
}  // namespace handeye::ddsmodel
