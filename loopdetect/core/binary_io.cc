#include "loopdetect/core/binary_io.h"

#include "loopdetect/core/checksum.h"

namespace loopdetect::internal {

std::string SealFile(const char magic[8], std::uint32_t version, const std::string& body) {
  std::string out(magic, 8);
  out.append(reinterpret_cast<const char*>(&version), sizeof(version));
  out.append(body);
  const std::uint64_t checksum = Hash64(out.data(), out.size());
  out.append(reinterpret_cast<const char*>(&checksum), sizeof(checksum));
  return out;
}

BinaryReader OpenSealedFile(const std::string& content, const std::string& path, const char magic[8],
                            std::uint32_t version, const std::string& what) {
  if (content.size() < 8 + 4 + 8) throw FormatError(path + ": truncated " + what + " file");
  if (std::memcmp(content.data(), magic, 8) != 0) throw FormatError(path + ": not a loopdetect " + what + " file (bad magic)");
  std::uint32_t file_version = 0;
  std::memcpy(&file_version, content.data() + 8, sizeof(file_version));
  if (file_version != version)
    throw FormatError(path + ": " + what + " format version " + std::to_string(file_version) +
                      " not supported (this build reads version " + std::to_string(version) + ")");
  std::uint64_t stored = 0;
  std::memcpy(&stored, content.data() + content.size() - 8, sizeof(stored));
  if (Hash64(content.data(), content.size() - 8) != stored)
    throw FormatError(path + ": " + what + " checksum mismatch (truncated or corrupt file)");
  return BinaryReader(content.data() + 12, content.size() - 20, path);
}

}  // namespace loopdetect::internal
