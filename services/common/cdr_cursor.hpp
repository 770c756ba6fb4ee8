#pragma once
// A minimal XCDR1 reader over serialized bytes (the body after the 4-byte encapsulation:
// alignment is relative to its first byte), for the few members a service needs of a
// sample without deserializing the whole type (strings are viewed, not copied).
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <span>
#include <string_view>
#include <utility>

namespace twin::dds {

class CdrCursor {
 public:
  CdrCursor(std::span<const std::byte> body, bool little) : body_(body), little_(little) {}

  // The encapsulation of `payload` (0x0000 CDR_BE, 0x0001 CDR_LE): false when it is none.
  static bool open(std::span<const std::byte> payload, std::span<const std::byte>& body, bool& little) {
    if (payload.size() < 4 || static_cast<unsigned char>(payload[0]) != 0 || static_cast<unsigned char>(payload[1]) > 1) return false;
    body = payload.subspan(4);
    little = static_cast<unsigned char>(payload[1]) == 1;
    return true;
  }

  template <class T>
  bool read(T& out) {
    align(sizeof(T));
    if (pos_ + sizeof(T) > body_.size()) return false;
    unsigned char bytes[sizeof(T)];
    std::memcpy(bytes, body_.data() + pos_, sizeof(T));
    if (!little_) {
      for (std::size_t i = 0; i < sizeof(T) / 2; ++i) std::swap(bytes[i], bytes[sizeof(T) - 1 - i]);
    }
    std::memcpy(&out, bytes, sizeof(T));
    pos_ += sizeof(T);
    return true;
  }

  // A sequence's length, refused when `min_element` bytes each would run past the end (a
  // corrupt length must not size a vector).
  bool read_length(std::uint32_t& n, std::size_t min_element) {
    return read(n) && static_cast<std::uint64_t>(n) * min_element <= body_.size() - pos_;
  }

  // A string's characters, in the bytes (valid while they are).
  bool read_string(std::string_view& out) {
    std::uint32_t length = 0;  // includes the terminating NUL
    if (!read(length)) return false;
    if (length == 0 || pos_ + length > body_.size()) return false;
    out = std::string_view(reinterpret_cast<const char*>(body_.data() + pos_), length - 1);
    pos_ += length;
    return true;
  }

 private:
  void align(std::size_t n) { pos_ = (pos_ + n - 1) / n * n; }
  std::span<const std::byte> body_;
  bool little_;
  std::size_t pos_ = 0;
};

}  // namespace twin::dds
