// Keys and MACs: key files are read with their permissions checked and every mistake named;
// a sealed datagram verifies under its key only; keygen writes a private, loadable key.

#include "craneguard/server/message_auth.h"

#include <sys/stat.h>
#include <unistd.h>

#include <array>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "craneguard/common/error.h"
#include "craneguard/server/protocol.h"
#include "test_paths.h"

namespace craneguard {
namespace {

namespace fs = std::filesystem;

class KeyFiles : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() / ("craneguard_keys_" + std::to_string(::getpid()) + "_" +
                                        ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }
  std::string Write(const std::string& name, const std::string& text, fs::perms mode = fs::perms::owner_read | fs::perms::owner_write) {
    const std::string path = (dir_ / name).string();
    std::ofstream(path) << text;
    fs::permissions(path, mode, fs::perm_options::replace);
    return path;
  }
  // The error message of loading `path`, or "" when it loaded.
  static std::string Error(const std::string& path) {
    try {
      LoadKeyFile(path);
      return "";
    } catch (const LoadError& e) {
      return e.what();
    }
  }
  fs::path dir_;
};

const std::string kHex = "000102030405060708090a0b0c0d0e0f101112131415161718191a1b1c1d1e1f";

TEST_F(KeyFiles, AKeyFileLoadsItsIdAndBytes) {
  const ClientKey k = LoadKeyFile(Write("a.key", "client_id: 7\nkey: " + kHex + "\n"));
  EXPECT_EQ(k.id, 7u);
  for (std::size_t i = 0; i < kKeySize; ++i) EXPECT_EQ(k.key[i], i);
  EXPECT_FALSE(k.demo);
}

TEST_F(KeyFiles, EveryMistakeIsNamed) {
  const auto all = fs::perms::owner_read | fs::perms::owner_write | fs::perms::group_read | fs::perms::others_read;
  const auto group_writable = fs::perms::owner_read | fs::perms::owner_write | fs::perms::group_write;
  struct Case {
    std::string name, text;
    fs::perms mode;
    std::string expected;
  } cases[] = {
      {"readable.key", "client_id: 1\nkey: " + kHex + "\n", all, "readable by group or others (mode 0644): chmod 600"},
      {"writable.key", "demo: true\nclient_id: 1\nkey: " + kHex + "\n", group_writable, "writable by group or others (mode 0620)"},
      {"short.key", "client_id: 1\nkey: 0001\n", fs::perms::owner_read, "key: must be 64 hexadecimal digits"},
      {"nothex.key", "client_id: 1\nkey: " + std::string(64, 'g') + "\n", fs::perms::owner_read, "key: must be 64 hexadecimal digits"},
      {"zero.key", "client_id: 1\nkey: " + std::string(64, '0') + "\n", fs::perms::owner_read, "all-zero key"},
      {"id0.key", "client_id: 0\nkey: " + kHex + "\n", fs::perms::owner_read, "client_id: must be an integer in [1, 4294967295]"},
      {"idfrac.key", "client_id: 1.5\nkey: " + kHex + "\n", fs::perms::owner_read, "client_id: must be an integer"},
      {"noid.key", "key: " + kHex + "\n", fs::perms::owner_read, "client_id"},
      {"extra.key", "client_id: 1\nkey: " + kHex + "\nsecret: 1\n", fs::perms::owner_read, "secret"},
  };
  for (const Case& c : cases) {
    const std::string path = Write(c.name, c.text, c.mode);
    const std::string e = Error(path);
    EXPECT_NE(e.find(path), std::string::npos) << c.name << ": " << e;
    EXPECT_NE(e.find(c.expected), std::string::npos) << c.name << ": " << e;
  }
  EXPECT_NE(Error((dir_ / "missing.key").string()).find("missing.key: no such file (expected a key file)"), std::string::npos);
  // The gate's refusals, on the descriptor it opened: a FIFO would never end, /dev/zero neither.
  ASSERT_EQ(mkfifo((dir_ / "fifo.key").c_str(), 0600), 0);
  fs::create_symlink("/dev/zero", dir_ / "devzero.key");
  fs::create_directory(dir_ / "folder.key");
  EXPECT_NE(Error((dir_ / "fifo.key").string()).find("fifo.key: not a regular file, expected a key file"), std::string::npos);
  EXPECT_NE(Error((dir_ / "devzero.key").string()).find("devzero.key: not a regular file, expected a key file"), std::string::npos);
  EXPECT_NE(Error((dir_ / "folder.key").string()).find("folder.key: is a folder, expected a key file"), std::string::npos);
}

TEST_F(KeyFiles, ADemoKeyMayBeWorldReadableAndSaysSo) {
  const auto all = fs::perms::owner_read | fs::perms::owner_write | fs::perms::group_read | fs::perms::others_read;
  const ClientKey k = LoadKeyFile(Write("demo.key", "demo: true\nclient_id: 2\nkey: " + kHex + "\n", all));
  EXPECT_TRUE(k.demo);
  // The shipped demo keys load as checked out (git gives them mode 0644).
  for (const char* name : {"crane", "scanner", "operator"})
    EXPECT_TRUE(LoadKeyFile(test::SourcePath(std::string("configs/demo_keys/") + name + ".key")).demo) << name;
}

TEST_F(KeyFiles, KeygenWritesAPrivateKeyThatLoadsAndNeverOverwrites) {
  const std::string path = (dir_ / "new.key").string();
  WriteNewKeyFile(path, 42);
  struct stat st {};
  ASSERT_EQ(::stat(path.c_str(), &st), 0);
  EXPECT_EQ(st.st_mode & 0777, 0600u);
  const ClientKey a = LoadKeyFile(path);
  EXPECT_EQ(a.id, 42u);
  EXPECT_FALSE(a.demo);
  try {
    WriteNewKeyFile(path, 43);
    FAIL() << "overwrote " << path;
  } catch (const LoadError& e) {
    EXPECT_NE(std::string(e.what()).find("exists already"), std::string::npos) << e.what();
  }
  EXPECT_EQ(LoadKeyFile(path).key, a.key);
  const std::string other = (dir_ / "other.key").string();
  WriteNewKeyFile(other, 42);
  EXPECT_NE(LoadKeyFile(other).key, a.key) << "two keys alike";
  EXPECT_EQ(std::distance(fs::directory_iterator(dir_), fs::directory_iterator{}), 2) << "a temporary file was left";
}

TEST(MessageAuth, ASealedDatagramVerifiesUnderItsKeyOnly) {
  std::array<uint8_t, kKeySize> a{}, b{};
  a.fill(1);
  b = a;
  b[31] ^= 0x80;
  const ClientKey ka = MakeClientKey(1, a.data(), a.size()), kb = MakeClientKey(1, b.data(), b.size());
  protocol::Header h;
  h.key_id = 1;
  std::vector<uint8_t> d(protocol::kMaxDatagram);
  const std::size_t n = protocol::EncodeTimeRequest(
      [] {
        protocol::Header r;
        r.type = protocol::MessageType::kStatusRequest;
        r.key_id = 1;
        return r;
      }(),
      {99}, d.data(), d.size());
  ASSERT_GT(n, 0u);
  EXPECT_FALSE(auth::Verify(ka, d.data(), n)) << "an unsealed (zero) MAC verified";
  ASSERT_TRUE(auth::Seal(ka, d.data(), n));
  EXPECT_TRUE(auth::Verify(ka, d.data(), n));
  EXPECT_FALSE(auth::Verify(kb, d.data(), n));
  EXPECT_FALSE(auth::Verify(ka, d.data(), n - 1));
  EXPECT_FALSE(auth::Seal(ka, d.data(), 10));
  EXPECT_THROW(MakeClientKey(0, a.data(), a.size()), ArgumentError);
  EXPECT_THROW(MakeClientKey(1, a.data(), 16), ArgumentError);
}

}  // namespace
}  // namespace craneguard
