#pragma once
/// @file
/// Authentication of the collision server's datagrams, used by the server and every client: each
/// client has a pre-shared 32-byte key (from a key file, never the command line) and an id sent
/// in the datagram's trailer; the MAC is libsodium's HMAC-SHA-512-256
/// (crypto_auth_hmacsha512256) over header, payload, key id and peer session. Which key may send
/// what (roles) and which sequences are fresh are the server's business (collision_service.cc);
/// this unit only seals and verifies. docs/protocol.md has a worked example.

#include <array>
#include <cstddef>
#include <cstdint>
#include <string>

namespace craneguard {

inline constexpr std::size_t kKeySize = 32;

/// One client's pre-shared key.
struct ClientKey {
  uint32_t id = 0;  ///< the key id on the wire, ≥ 1 (0: no key)
  std::array<uint8_t, kKeySize> key{};
  bool demo = false;  ///< the file says `demo: true`: a published key, for the bundled examples only
  std::string file;   ///< where it came from ("" when given as bytes)
  bool valid() const { return id != 0; }
};

/// Reads a key file (YAML):
///
///     client_id: 1          # 1 … 2^32−1, the id the server's config knows the client by
///     key: 64 hex digits    # 32 random bytes (craneguard keygen writes one)
///     demo: true            # optional: a published demo key (allowed to be world-readable)
///
/// The file must not be writable by group or others, and, unless it is a demo key, not readable
/// by them either (chmod 600). @throws LoadError naming the file and what is wrong.
ClientKey LoadKeyFile(const std::string& path);

/// A key from bytes (an embedded controller without a file system). @throws ArgumentError.
ClientKey MakeClientKey(uint32_t id, const uint8_t* key, std::size_t size);

/// Writes a new key file with a random key (libsodium's randombytes), mode 0600, atomically
/// (a temporary file renamed into place). @throws LoadError naming the file.
void WriteNewKeyFile(const std::string& path, uint32_t id);

namespace auth {

/// Writes the MAC of `datagram` (`size` bytes from a protocol encoder: header, payload and
/// trailer) into its last kMacSize bytes. False when `size` is too small. RT-safe: no
/// allocation, no lock, no throw.
bool Seal(const ClientKey& key, uint8_t* datagram, std::size_t size) noexcept;

/// True when the last kMacSize bytes of `datagram` are the MAC of the rest under `key`
/// (constant-time comparison). RT-safe.
bool Verify(const ClientKey& key, const uint8_t* datagram, std::size_t size) noexcept;

}  // namespace auth
}  // namespace craneguard
