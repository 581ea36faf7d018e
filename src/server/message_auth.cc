#include "craneguard/server/message_auth.h"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <filesystem>

#include <sodium.h>

#include "common/input_file.h"
#include "common/yaml_reader.h"
#include "craneguard/common/error.h"
#include "craneguard/server/protocol.h"

namespace craneguard {
namespace {

static_assert(kKeySize == crypto_auth_hmacsha512256_KEYBYTES);
static_assert(protocol::kMacSize == crypto_auth_hmacsha512256_BYTES);

void InitSodium() {
  // Idempotent and thread-safe; needed before randombytes and recommended before anything.
  if (sodium_init() < 0) throw LoadError("libsodium", "cannot initialise");
}

int HexDigit(char c) {
  if (c >= '0' && c <= '9') return c - '0';
  if (c >= 'a' && c <= 'f') return c - 'a' + 10;
  if (c >= 'A' && c <= 'F') return c - 'A' + 10;
  return -1;
}

}  // namespace

ClientKey LoadKeyFile(const std::string& path) {
  InitSodium();
  // The mode checked and the key read are those of one opened file (a key swapped in between
  // would otherwise be read under the checked file's mode).
  const internal::InputFile file = internal::InputFile::Open(path, internal::kMaxYamlBytes, "a key file");
  struct stat st {};
  if (::fstat(file.fd(), &st) != 0) throw LoadError(path, std::string("cannot read the key file: ") + std::strerror(errno));
  const auto reader = internal::YamlReader::Load(file);
  reader.CheckKeys({"client_id", "key", "demo"});
  ClientKey k;
  k.file = path;
  k.demo = reader.Bool("demo", false);
  char mode[8];
  std::snprintf(mode, sizeof mode, "%04o", static_cast<unsigned>(st.st_mode & 07777));
  // Whoever can write the file can replace the key; whoever can read it can forge datagrams.
  if (st.st_mode & (S_IWGRP | S_IWOTH))
    throw LoadError(path, std::string("the key file is writable by group or others (mode ") + mode + "): chmod 600 " + path);
  if (!k.demo && (st.st_mode & (S_IRGRP | S_IROTH)))
    throw LoadError(path, std::string("the key file is readable by group or others (mode ") + mode + "): chmod 600 " + path);
  const double id = reader.Double("client_id");
  if (!(id >= 1 && id <= 4294967295.0) || id != static_cast<double>(static_cast<uint64_t>(id)))
    throw LoadError(reader.Where("client_id"), "must be an integer in [1, 4294967295]");
  k.id = static_cast<uint32_t>(id);
  const std::string hex = reader.String("key");
  if (hex.size() != 2 * kKeySize) throw LoadError(reader.Where("key"), "must be 64 hexadecimal digits (32 bytes), got " + std::to_string(hex.size()) + " characters");
  for (std::size_t i = 0; i < kKeySize; ++i) {
    const int hi = HexDigit(hex[2 * i]), lo = HexDigit(hex[2 * i + 1]);
    if (hi < 0 || lo < 0) throw LoadError(reader.Where("key"), "must be 64 hexadecimal digits (32 bytes)");
    k.key[i] = static_cast<uint8_t>(hi * 16 + lo);
  }
  if (sodium_is_zero(k.key.data(), k.key.size())) throw LoadError(reader.Where("key"), "an all-zero key is not a key");
  return k;
}

ClientKey MakeClientKey(uint32_t id, const uint8_t* key, std::size_t size) {
  InitSodium();
  CG_THROW_UNLESS(id != 0, "the client id must be ≥ 1");
  CG_THROW_UNLESS(key != nullptr && size == kKeySize, "a key is ", kKeySize, " bytes, got ", size);
  CG_THROW_UNLESS(!sodium_is_zero(key, size), "an all-zero key is not a key");
  ClientKey k;
  k.id = id;
  std::memcpy(k.key.data(), key, kKeySize);
  return k;
}

void WriteNewKeyFile(const std::string& path, uint32_t id) {
  InitSodium();
  if (id == 0) throw LoadError(path, "the client id must be ≥ 1");
  if (internal::PathExists(path)) throw LoadError(path, "exists already: a key is not overwritten");
  std::array<uint8_t, kKeySize> key{};
  randombytes_buf(key.data(), key.size());
  std::string text = "# craneguard client key: keep it secret (mode 0600); the server's config names this file.\nclient_id: " +
                     std::to_string(id) + "\nkey: ";
  static constexpr char kHex[] = "0123456789abcdef";
  for (uint8_t b : key) {
    text += kHex[b >> 4];
    text += kHex[b & 15];
  }
  text += "\n";
  sodium_memzero(key.data(), key.size());
  const std::string temporary = path + ".tmp" + std::to_string(::getpid());
  const int fd = ::open(temporary.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, 0600);
  if (fd < 0) throw LoadError(path, std::string("cannot create: ") + std::strerror(errno));
  const bool written = ::write(fd, text.data(), text.size()) == static_cast<ssize_t>(text.size()) && ::fsync(fd) == 0;
  const int write_errno = errno;
  const bool closed = ::close(fd) == 0;
  sodium_memzero(text.data(), text.size());
  if (!written || !closed || ::rename(temporary.c_str(), path.c_str()) != 0) {
    const int e = written && closed ? errno : write_errno;
    ::unlink(temporary.c_str());
    throw LoadError(path, std::string("cannot write: ") + std::strerror(e));
  }
}

namespace auth {

bool Seal(const ClientKey& key, uint8_t* datagram, std::size_t size) noexcept {
  if (size < protocol::kHeaderSize + protocol::kTrailerSize) return false;
  const std::size_t covered = size - protocol::kMacSize;
  crypto_auth_hmacsha512256(datagram + covered, datagram, covered, key.key.data());
  return true;
}

bool Verify(const ClientKey& key, const uint8_t* datagram, std::size_t size) noexcept {
  if (size < protocol::kHeaderSize + protocol::kTrailerSize) return false;
  const std::size_t covered = size - protocol::kMacSize;
  return crypto_auth_hmacsha512256_verify(datagram + covered, datagram, covered, key.key.data()) == 0;
}

}  // namespace auth
}  // namespace craneguard
