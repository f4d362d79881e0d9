#include "plugin_loader.hpp"

#include <gtest/gtest.h>

#include "support/test_paths.hpp"

namespace handeye {
namespace {

std::string variant(const std::string& name) { return test::test_plugin_dir() + "/" + name + ".so"; }

std::string refusal(const std::string& name) {
  auto lib = PluginLibrary::open(variant(name));
  EXPECT_FALSE(lib.ok()) << name << " should be refused";
  return lib.ok() ? std::string() : lib.error();
}

TEST(PluginLoader, AcceptsAWellFormedPlugin) {
  auto lib = PluginLibrary::open(variant("abi_good"));
  ASSERT_TRUE(lib.ok()) << lib.error();
  const PluginInfo& i = lib.value()->info();
  EXPECT_EQ(i.name, "abi_good");
  EXPECT_EQ(i.kind, PluginKind::hardware);
  EXPECT_EQ(i.abi_major, kAbiMajor);
  EXPECT_EQ(i.sdk_hash, HANDEYE_SDK_HASH);
  auto c = lib.value()->create();
  ASSERT_TRUE(c.ok()) << c.error();
  EXPECT_NE(c.value()->as_hardware(), nullptr);
  EXPECT_EQ(c.value()->as_behaviour(), nullptr);
}

TEST(PluginLoader, ShippedPluginsAreAccepted) {
  for (const char* name : {"mock_hardware", "hold"}) {
    auto lib = PluginLibrary::open(test::plugin_dir() + "/" + name + ".so");
    ASSERT_TRUE(lib.ok()) << lib.error();
    EXPECT_EQ(lib.value()->info().name, name);
  }
}

TEST(PluginLoader, RefusalsNameFileFieldExpectedAndFound) {
  const std::string p = test::test_plugin_dir();
  EXPECT_EQ(refusal("abi_bad_magic"),
            "plugin " + p + "/abi_bad_magic.so refused: magic: expected 0x45594548, found 0xdeadbeef");
  EXPECT_EQ(refusal("abi_major_mismatch"), "plugin " + p +
                                               "/abi_major_mismatch.so refused: ABI major: expected " +
                                               std::to_string(kAbiMajor) + ", found 99");
  EXPECT_EQ(refusal("abi_minor_newer"), "plugin " + p +
                                            "/abi_minor_newer.so refused: ABI minor: expected at most " +
                                            std::to_string(kAbiMinor) + ", found 99");
  EXPECT_EQ(refusal("abi_short_struct"),
            "plugin " + p + "/abi_short_struct.so refused: descriptor size: expected at least " +
                std::to_string(sizeof(handeye_plugin_descriptor)) + ", found 16");
  EXPECT_EQ(refusal("abi_bad_kind"), "plugin " + p +
                                         "/abi_bad_kind.so refused: kind: expected hardware, vision, "
                                         "learner or behaviour, found 42");
  EXPECT_EQ(refusal("abi_bad_hash"), "plugin " + p + "/abi_bad_hash.so refused: SDK header hash: expected " +
                                         std::string(HANDEYE_SDK_HASH) + ", found 0000000000000000");
  EXPECT_EQ(refusal("abi_bad_compiler"), "plugin " + p + "/abi_bad_compiler.so refused: compiler: expected " +
                                             std::string(HANDEYE_COMPILER_ID) + ", found clang 99");
  EXPECT_EQ(refusal("abi_bad_stdlib"),
            "plugin " + p + "/abi_bad_stdlib.so refused: C++ standard library ABI: expected " +
                std::string(HANDEYE_STDLIB_ID) + ", found libc++ abi=1");
  EXPECT_EQ(refusal("abi_null_descriptor"),
            "plugin " + p + "/abi_null_descriptor.so refused: entry symbol returned no descriptor");
  EXPECT_EQ(refusal("abi_no_factory"), "plugin " + p + "/abi_no_factory.so refused: descriptor has no factory");
}

TEST(PluginLoader, MissingFileNoEntryUndefinedSymbolNotElf) {
  const std::string p = test::test_plugin_dir();
  EXPECT_EQ(refusal("does_not_exist"), "plugin " + p + "/does_not_exist.so refused: no such file");
  EXPECT_NE(refusal("abi_no_entry").find("no entry symbol handeye_plugin_entry"), std::string::npos);
  const std::string undefined = refusal("abi_undefined_symbol");
  EXPECT_NE(undefined.find("cannot be loaded"), std::string::npos) << undefined;
  EXPECT_NE(undefined.find("handeye_test_symbol_that_does_not_exist"), std::string::npos) << undefined;
  EXPECT_NE(refusal("abi_not_elf").find("cannot be loaded"), std::string::npos);
}

TEST(PluginLoader, ThrowingFactoriesAreReportedNotPropagated) {
  auto lib = PluginLibrary::open(variant("abi_throwing_factory"));
  ASSERT_TRUE(lib.ok()) << lib.error();
  auto c = lib.value()->create();
  ASSERT_FALSE(c.ok());
  EXPECT_EQ(c.error(), "plugin abi_throwing_factory (" + variant("abi_throwing_factory") +
                           "): factory failed: no device on /dev/ttyUSB9");

  auto raw = PluginLibrary::open(variant("abi_raw_throwing_factory"));
  ASSERT_TRUE(raw.ok()) << raw.error();
  auto rc = raw.value()->create();
  ASSERT_FALSE(rc.ok());
  EXPECT_NE(rc.error().find("factory threw: raw factory exception"), std::string::npos) << rc.error();
}

TEST(PluginLoader, ComponentKeepsItsPluginLoaded) {
  ComponentPtr c;
  {
    auto lib = PluginLibrary::open(variant("abi_good"));
    ASSERT_TRUE(lib.ok());
    auto made = lib.value()->create();
    ASSERT_TRUE(made.ok());
    c = std::move(made.value());
  }
  // The library object is gone from this scope; the component's code must
  // still be mapped.
  Params p;
  EXPECT_TRUE(c->on_configure(p).ok());
  c.reset();
}

TEST(PluginLoader, FindsByNameOnTheSearchPath) {
  auto f = find_plugin_file("hold", {"/nonexistent", test::plugin_dir()});
  ASSERT_TRUE(f.ok());
  EXPECT_EQ(f.value(), test::plugin_dir() + "/hold.so");
  auto missing = find_plugin_file("nothing", {"/a", "/b"});
  ASSERT_FALSE(missing.ok());
  EXPECT_EQ(missing.error(), "plugin 'nothing' not found (looked for nothing.so in /a, /b)");
  EXPECT_EQ(split_search_path("/a::/b:"), (std::vector<std::string>{"/a", "/b"}));
}

TEST(PluginLoader, ScanListsAcceptedAndRefused) {
  const auto entries = scan_plugins({test::test_plugin_dir()});
  int accepted = 0, refused = 0;
  for (const auto& e : entries) {
    if (e.accepted) {
      ++accepted;
    } else {
      ++refused;
      EXPECT_NE(e.error.find(e.path), std::string::npos) << "a refusal names its file";
    }
  }
  EXPECT_GE(accepted, 5);
  EXPECT_GE(refused, 12);
}

TEST(PluginLoader, HostFingerprintMismatchIsRefused) {
  HostFingerprint host;
  host.abi_minor = kAbiMinor;
  host.sdk_hash = "ffffffffffffffff";
  auto lib = PluginLibrary::open(variant("abi_good"), host);
  ASSERT_FALSE(lib.ok());
  EXPECT_NE(lib.error().find("SDK header hash: expected ffffffffffffffff, found " HANDEYE_SDK_HASH),
            std::string::npos);
}

}  // namespace
}  // namespace handeye
