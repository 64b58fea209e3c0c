// Little-endian binary serialisation into / out of memory buffers. The reader checks every read
// and every element count against the bytes that remain, so a corrupt size field raises a
// FormatError instead of a huge allocation.
#pragma once

#include <cstdint>
#include <cstring>
#include <string>
#include <type_traits>
#include <vector>

#include "loopdetect/errors.h"

namespace loopdetect::internal {

class BinaryWriter {
 public:
  template <typename T>
  void Put(const T& value) {
    static_assert(std::is_trivially_copyable<T>::value, "plain data only");
    buffer_.append(reinterpret_cast<const char*>(&value), sizeof(T));
  }
  template <typename T>
  void PutVector(const std::vector<T>& values) {
    Put<std::uint64_t>(values.size());
    buffer_.append(reinterpret_cast<const char*>(values.data()), values.size() * sizeof(T));
  }
  void PutString(const std::string& s) {
    Put<std::uint64_t>(s.size());
    buffer_.append(s);
  }
  void PutBytes(const void* data, std::size_t size) { buffer_.append(static_cast<const char*>(data), size); }
  const std::string& buffer() const { return buffer_; }
  std::string& buffer() { return buffer_; }

 private:
  std::string buffer_;
};

class BinaryReader {
 public:
  BinaryReader(const char* data, std::size_t size, std::string source) : data_(data), size_(size), source_(std::move(source)) {}

  template <typename T>
  T Get() {
    static_assert(std::is_trivially_copyable<T>::value, "plain data only");
    Need(sizeof(T));
    T value;
    std::memcpy(&value, data_ + offset_, sizeof(T));
    offset_ += sizeof(T);
    return value;
  }
  template <typename T>
  std::vector<T> GetVector() {
    const std::uint64_t count = Get<std::uint64_t>();
    if (count > (size_ - offset_) / sizeof(T)) Fail("element count " + std::to_string(count) + " exceeds the file size");
    std::vector<T> values(static_cast<std::size_t>(count));
    if (count != 0) std::memcpy(values.data(), data_ + offset_, count * sizeof(T));  // data() may be null
    offset_ += count * sizeof(T);
    return values;
  }
  std::string GetString() {
    const std::uint64_t count = Get<std::uint64_t>();
    if (count > size_ - offset_) Fail("string length exceeds the file size");
    std::string s(data_ + offset_, static_cast<std::size_t>(count));
    offset_ += count;
    return s;
  }
  void GetBytes(void* out, std::size_t size) {
    Need(size);
    std::memcpy(out, data_ + offset_, size);
    offset_ += size;
  }
  std::size_t offset() const { return offset_; }
  std::size_t remaining() const { return size_ - offset_; }
  const std::string& source() const { return source_; }
  [[noreturn]] void Fail(const std::string& what) const {
    throw FormatError(source_ + ": " + what + " (at byte " + std::to_string(offset_) + ")");
  }

 private:
  void Need(std::size_t bytes) const {
    if (bytes > size_ - offset_) Fail("truncated file");
  }
  const char* data_;
  std::size_t size_;
  std::size_t offset_ = 0;
  std::string source_;
};

// Files of our own formats: 8-byte magic, u32 version, body, u64 Hash64 of everything before it.
std::string SealFile(const char magic[8], std::uint32_t version, const std::string& body);
// Checks magic, version and checksum of `content` read from `path`; returns a reader over the body.
BinaryReader OpenSealedFile(const std::string& content, const std::string& path, const char magic[8],
                            std::uint32_t version, const std::string& what);

}  // namespace loopdetect::internal
