#pragma once
// Little-endian record serialisation helpers (appending to a byte vector) and a bounds-checked
// parser over a record body. Internal to tn::record.

#include <cstdint>
#include <cstring>
#include <map>
#include <string>
#include <vector>

namespace tn::record::detail {

using Bytes = std::vector<std::uint8_t>;

inline void put_u8(Bytes& b, std::uint8_t v) { b.push_back(v); }
inline void put_u16(Bytes& b, std::uint16_t v) {
  b.push_back(static_cast<std::uint8_t>(v));
  b.push_back(static_cast<std::uint8_t>(v >> 8));
}
inline void put_u32(Bytes& b, std::uint32_t v) {
  for (int i = 0; i < 4; ++i) b.push_back(static_cast<std::uint8_t>(v >> (8 * i)));
}
inline void put_u64(Bytes& b, std::uint64_t v) {
  for (int i = 0; i < 8; ++i) b.push_back(static_cast<std::uint8_t>(v >> (8 * i)));
}
inline void put_bytes(Bytes& b, const void* p, std::size_t n) {
  const auto* c = static_cast<const std::uint8_t*>(p);
  b.insert(b.end(), c, c + n);
}
inline void put_string(Bytes& b, const std::string& s) {
  put_u32(b, static_cast<std::uint32_t>(s.size()));
  put_bytes(b, s.data(), s.size());
}
inline void put_string_map(Bytes& b, const std::map<std::string, std::string>& m) {
  std::uint64_t n = 0;
  for (const auto& [k, v] : m) n += 8 + k.size() + v.size();
  put_u32(b, static_cast<std::uint32_t>(n));
  for (const auto& [k, v] : m) {
    put_string(b, k);
    put_string(b, v);
  }
}
/// A u32 byte length, then (u16 key, u64 value) pairs: Statistics' and ChunkIndex's maps.
inline void put_u16_u64_map(Bytes& b, const std::map<std::uint16_t, std::uint64_t>& m) {
  put_u32(b, static_cast<std::uint32_t>(m.size() * 10));
  for (const auto& [k, v] : m) {
    put_u16(b, k);
    put_u64(b, v);
  }
}
/// Overwrites 8 bytes at `at` (a length placeholder).
inline void patch_u64(Bytes& b, std::size_t at, std::uint64_t v) {
  for (int i = 0; i < 8; ++i) b[at + i] = static_cast<std::uint8_t>(v >> (8 * i));
}
/// Starts a record: opcode + length placeholder; returns where the length goes.
inline std::size_t begin_record(Bytes& b, std::uint8_t op) {
  put_u8(b, op);
  const std::size_t at = b.size();
  put_u64(b, 0);
  return at;
}
inline void end_record(Bytes& b, std::size_t length_at) { patch_u64(b, length_at, b.size() - length_at - 8); }

inline std::uint16_t get_u16(const std::uint8_t* p) { return static_cast<std::uint16_t>(p[0] | (p[1] << 8)); }
inline std::uint32_t get_u32(const std::uint8_t* p) {
  return static_cast<std::uint32_t>(p[0]) | (static_cast<std::uint32_t>(p[1]) << 8) |
         (static_cast<std::uint32_t>(p[2]) << 16) | (static_cast<std::uint32_t>(p[3]) << 24);
}
inline std::uint64_t get_u64(const std::uint8_t* p) {
  return static_cast<std::uint64_t>(get_u32(p)) | (static_cast<std::uint64_t>(get_u32(p + 4)) << 32);
}

/// Reads fields off a record body; the first failure is remembered with the field's name.
class Parser {
 public:
  Parser(const std::uint8_t* p, std::size_t n) : p_(p), n_(n) {}
  bool ok() const { return error_.empty(); }
  const std::string& error() const { return error_; }
  std::size_t pos() const { return pos_; }
  std::size_t left() const { return n_ - pos_; }
  const std::uint8_t* here() const { return p_ + pos_; }

  std::uint8_t u8(const char* field) { return need(1, field) ? p_[pos_++] : 0; }
  std::uint16_t u16(const char* field) {
    if (!need(2, field)) return 0;
    pos_ += 2;
    return get_u16(p_ + pos_ - 2);
  }
  std::uint32_t u32(const char* field) {
    if (!need(4, field)) return 0;
    pos_ += 4;
    return get_u32(p_ + pos_ - 4);
  }
  std::uint64_t u64(const char* field) {
    if (!need(8, field)) return 0;
    pos_ += 8;
    return get_u64(p_ + pos_ - 8);
  }
  std::string string(const char* field) {
    const std::uint32_t len = u32(field);
    if (!need(len, field)) return {};
    std::string s(reinterpret_cast<const char*>(p_ + pos_), len);
    pos_ += len;
    return s;
  }
  std::map<std::string, std::string> string_map(const char* field) {
    std::map<std::string, std::string> m;
    const std::uint32_t len = u32(field);
    if (!need(len, field)) return m;
    Parser sub(p_ + pos_, len);
    while (sub.ok() && sub.left() > 0) {
      std::string k = sub.string(field);
      std::string v = sub.string(field);
      if (sub.ok()) m.emplace(std::move(k), std::move(v));
    }
    if (!sub.ok()) fail(field);
    pos_ += len;
    return m;
  }
  /// The map put_u16_u64_map writes, into `m`; false (with ok() still true) when its length is not a
  /// multiple of 10 bytes.
  bool u16_u64_map(const char* field, std::map<std::uint16_t, std::uint64_t>& m) {
    std::size_t len = 0;
    const std::uint8_t* d = block32(field, len);
    if (!ok()) return true;
    if (len % 10 != 0) return false;
    for (std::size_t i = 0; i < len; i += 10) m[get_u16(d + i)] = get_u64(d + i + 2);
    return true;
  }
  /// A u32-length-prefixed block; returns its start and length.
  const std::uint8_t* block32(const char* field, std::size_t& len) {
    len = u32(field);
    if (!need(len, field)) return nullptr;
    pos_ += len;
    return p_ + pos_ - len;
  }
  const std::uint8_t* block64(const char* field, std::size_t& len) {
    const std::uint64_t l = u64(field);
    if (!ok() || l > left()) {
      fail(field);
      return nullptr;
    }
    len = static_cast<std::size_t>(l);
    pos_ += len;
    return p_ + pos_ - len;
  }

 private:
  bool need(std::uint64_t n, const char* field) {
    if (!ok()) return false;
    if (n > n_ - pos_) {
      fail(field);
      return false;
    }
    return true;
  }
  void fail(const char* field) {
    if (error_.empty()) error_ = std::string("field '") + field + "' runs past the end of the record";
  }
  const std::uint8_t* p_;
  std::size_t n_;
  std::size_t pos_ = 0;
  std::string error_;
};

}  // namespace tn::record::detail
