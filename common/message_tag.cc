#include "common/message_tag.h"

#include <fcntl.h>
#include <openssl/core_names.h>
#include <openssl/crypto.h>
#include <openssl/evp.h>
#include <openssl/params.h>
#include <sys/random.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <stdexcept>

namespace bdrl {

struct MessageTagger::Impl {
  EVP_MAC* mac = nullptr;
  EVP_MAC_CTX* ctx = nullptr;
  ~Impl() {
    EVP_MAC_CTX_free(ctx);
    EVP_MAC_free(mac);
  }
};

MessageTagger::MessageTagger(const std::vector<uint8_t>& key) : impl_(std::make_unique<Impl>()) {
  if (key.empty()) throw std::invalid_argument("MessageTagger: empty key");
  impl_->mac = EVP_MAC_fetch(nullptr, "HMAC", nullptr);
  if (impl_->mac != nullptr) impl_->ctx = EVP_MAC_CTX_new(impl_->mac);
  char digest[] = "SHA256";
  const OSSL_PARAM params[] = {OSSL_PARAM_construct_utf8_string(OSSL_MAC_PARAM_DIGEST, digest, 0),
                               OSSL_PARAM_construct_end()};
  if (impl_->ctx == nullptr || EVP_MAC_init(impl_->ctx, key.data(), key.size(), params) != 1) {
    throw std::runtime_error("MessageTagger: OpenSSL cannot set up HMAC-SHA256");
  }
}

MessageTagger::~MessageTagger() = default;

void MessageTagger::Tag(const std::string& channel, const void* payload, size_t size,
                        uint8_t* out) {
  // A null key re-initialises with the key already set: one context for every message.
  const uint8_t separator = 0;
  size_t length = 0;
  if (EVP_MAC_init(impl_->ctx, nullptr, 0, nullptr) != 1 ||
      EVP_MAC_update(impl_->ctx, reinterpret_cast<const uint8_t*>(channel.data()),
                     channel.size()) != 1 ||
      EVP_MAC_update(impl_->ctx, &separator, 1) != 1 ||
      EVP_MAC_update(impl_->ctx, static_cast<const uint8_t*>(payload), size) != 1 ||
      EVP_MAC_final(impl_->ctx, out, &length, lcm_wire::kTagBytes) != 1 ||
      length != lcm_wire::kTagBytes) {
    throw std::runtime_error("MessageTagger: HMAC-SHA256 failed");
  }
}

void MessageTagger::Hmac(const void* bytes, size_t size, uint8_t* out) {
  size_t length = 0;
  if (EVP_MAC_init(impl_->ctx, nullptr, 0, nullptr) != 1 ||
      EVP_MAC_update(impl_->ctx, static_cast<const uint8_t*>(bytes), size) != 1 ||
      EVP_MAC_final(impl_->ctx, out, &length, lcm_wire::kTagBytes) != 1 ||
      length != lcm_wire::kTagBytes) {
    throw std::runtime_error("MessageTagger: HMAC-SHA256 failed");
  }
}

void MessageTagger::AppendTrailer(const std::string& channel, uint8_t* payload, size_t size) {
  std::memcpy(payload + size, lcm_wire::kTagMagic, sizeof(lcm_wire::kTagMagic));
  Tag(channel, payload, size, payload + size + sizeof(lcm_wire::kTagMagic));
}

MessageTagger::Verdict MessageTagger::Verify(const std::string& channel, const void* data,
                                             size_t size) {
  const auto* bytes = static_cast<const uint8_t*>(data);
  if (size < lcm_wire::kTagTrailerBytes ||
      !lcm_wire::IsTagTrailer(bytes + size - lcm_wire::kTagTrailerBytes,
                              lcm_wire::kTagTrailerBytes)) {
    return Verdict::kUntagged;
  }
  const size_t payload = size - lcm_wire::kTagTrailerBytes;
  uint8_t expected[lcm_wire::kTagBytes];
  Tag(channel, bytes, payload, expected);
  const uint8_t* found = bytes + size - lcm_wire::kTagBytes;
  return CRYPTO_memcmp(expected, found, lcm_wire::kTagBytes) == 0 ? Verdict::kOk
                                                                  : Verdict::kWrongTag;
}

std::vector<uint8_t> ReadKeyFile(const std::string& path) {
  const int fd = open(path.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0) throw std::runtime_error("key file " + path + ": " + std::strerror(errno));
  struct stat st {};
  std::vector<uint8_t> key(kRunKeyBytes + 1);
  ssize_t got = -1;
  if (fstat(fd, &st) == 0) got = read(fd, key.data(), key.size());
  close(fd);
  if ((st.st_mode & 077) != 0) {
    throw std::runtime_error("key file " + path + " is readable or writable by others: chmod 600");
  }
  if (got != static_cast<ssize_t>(kRunKeyBytes)) {
    throw std::runtime_error("key file " + path + " must hold exactly " +
                             std::to_string(kRunKeyBytes) + " bytes");
  }
  key.resize(kRunKeyBytes);
  return key;
}

void CreateKeyFile(const std::string& path) {
  uint8_t key[kRunKeyBytes];
  size_t filled = 0;
  while (filled < sizeof(key)) {
    const ssize_t got = getrandom(key + filled, sizeof(key) - filled, 0);
    if (got < 0 && errno == EINTR) continue;
    if (got < 0) throw std::runtime_error(std::string("getrandom: ") + std::strerror(errno));
    filled += static_cast<size_t>(got);
  }
  const std::string tmp = path + ".tmp";
  unlink(tmp.c_str());
  // O_EXCL with mode 0600: the key is never in a file others could open, even briefly.
  const int fd = open(tmp.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, 0600);
  if (fd < 0) throw std::runtime_error("key file " + tmp + ": " + std::strerror(errno));
  const bool written = write(fd, key, sizeof(key)) == static_cast<ssize_t>(sizeof(key)) &&
                       fchmod(fd, 0600) == 0 && fsync(fd) == 0;
  close(fd);
  OPENSSL_cleanse(key, sizeof(key));
  if (!written || std::rename(tmp.c_str(), path.c_str()) != 0) {
    unlink(tmp.c_str());
    throw std::runtime_error("key file " + path + ": cannot write: " + std::strerror(errno));
  }
}

}  // namespace bdrl
