// loopdetect's own vocabulary file (.ldv), little-endian:
//   header (64 bytes): magic "LDVOC\r\n\x1a", u32 version (1), u32 descriptor type (1 = 256-bit
//   binary), u32 descriptor bytes (32), u32 branching, u32 levels, u32 weighting, u32 scoring,
//   u32 reserved (0), u64 node count N, u64 word count W, u64 payload bytes;
//   payload: N x 32 descriptor bytes, N x u32 parent, N x u32 first child, N x u16 child count,
//   N x u32 word of node, W x u32 node of word, W x f64 word weight (each array padded to 8 bytes);
//   trailer: u64 Hash64 of header + payload.
// The counts are checked against the file size before anything is allocated, and the tree is
// validated after the checksum, so a crafted file can neither over-allocate nor crash a walk.
#include <cstdio>
#include <cstring>
#include <memory>

#include "loopdetect/core/checksum.h"
#include "loopdetect/core/file_util.h"
#include "loopdetect/core/huge_pages.h"
#include "loopdetect/errors.h"
#include "loopdetect/vocabulary/vocabulary_access.h"

namespace loopdetect::internal {

const char kVocabularyMagic[8] = {'L', 'D', 'V', 'O', 'C', '\r', '\n', '\x1a'};

namespace {

constexpr std::uint32_t kVersion = 1;
constexpr std::uint32_t kDescriptorType256 = 1;

struct Header {
  char magic[8];
  std::uint32_t version;
  std::uint32_t descriptor_type;
  std::uint32_t descriptor_bytes;
  std::uint32_t branching;
  std::uint32_t levels;
  std::uint32_t weighting;
  std::uint32_t scoring;
  std::uint32_t reserved;
  std::uint64_t node_count;
  std::uint64_t word_count;
  std::uint64_t payload_bytes;
};
static_assert(sizeof(Header) == 64, "header layout");

constexpr std::uint64_t Padded(std::uint64_t bytes) { return (bytes + 7) / 8 * 8; }

std::uint64_t PayloadBytes(std::uint64_t n, std::uint64_t w) {
  return Padded(n * 32) + Padded(n * 4) * 3 + Padded(n * 2) + Padded(w * 4) + Padded(w * 8);
}

struct FileCloser {
  void operator()(std::FILE* f) const { std::fclose(f); }
};

class Reader {
 public:
  Reader(std::FILE* file, const std::string& path) : file_(file), path_(path) {}
  void Read(void* data, std::size_t bytes) {
    if (bytes && std::fread(data, 1, bytes, file_) != bytes)
      throw FormatError(path_ + ": truncated vocabulary file");
    hasher_.Update(data, bytes);
  }
  template <typename T>
  void ReadArray(std::vector<T>* v, std::uint64_t count) {
    ReserveHuge(v, count);
    v->resize(count);
    Read(v->data(), count * sizeof(T));
    const std::uint64_t pad = Padded(count * sizeof(T)) - count * sizeof(T);
    char zeros[8];
    Read(zeros, pad);
  }
  std::uint64_t Checksum() const { return hasher_.Finish(); }

 private:
  std::FILE* file_;
  const std::string& path_;
  Hasher hasher_;
};

template <typename T>
void AppendArray(std::string* out, const std::vector<T>& v) {
  const std::size_t bytes = v.size() * sizeof(T);
  out->append(reinterpret_cast<const char*>(v.data()), bytes);
  out->append(Padded(bytes) - bytes, '\0');
}

}  // namespace

namespace {

// Opens `path`, reads its header and checks it against itself and the file size (the checks
// that come before any allocation); `reader`, when given, hashes the header.
Header ReadCheckedHeader(std::FILE* file, const std::string& path, Reader* reader) {
  std::fseek(file, 0, SEEK_END);
  const long file_size = std::ftell(file);
  std::fseek(file, 0, SEEK_SET);
  Header h{};
  if (file_size < static_cast<long>(sizeof(Header) + 8)) throw FormatError(path + ": truncated vocabulary file (no header)");
  if (reader) {
    reader->Read(&h, sizeof(h));
  } else if (std::fread(&h, 1, sizeof(h), file) != sizeof(h)) {
    throw FormatError(path + ": truncated vocabulary file");
  }
  if (std::memcmp(h.magic, kVocabularyMagic, sizeof(h.magic)) != 0) throw FormatError(path + ": not a loopdetect vocabulary (bad magic)");
  if (h.version != kVersion)
    throw FormatError(path + ": vocabulary format version " + std::to_string(h.version) + " not supported (this build reads version " +
                      std::to_string(kVersion) + ")");
  if (h.descriptor_type != kDescriptorType256 || h.descriptor_bytes != 32)
    throw FormatError(path + ": vocabulary of descriptor type " + std::to_string(h.descriptor_type) + " with " +
                      std::to_string(h.descriptor_bytes) + "-byte descriptors; expected 256-bit binary (32 bytes)");
  if (h.weighting > 3 || h.scoring > 5) throw FormatError(path + ": unknown weighting or scoring type");
  if (h.node_count >= (1ull << 32) || h.word_count > h.node_count ||
      h.payload_bytes != PayloadBytes(h.node_count, h.word_count) ||
      static_cast<std::uint64_t>(file_size) != sizeof(Header) + h.payload_bytes + 8)
    throw FormatError(path + ": vocabulary header does not match the file size (truncated or corrupt)");
  return h;
}

}  // namespace

BinaryVocabularyHeader ReadBinaryVocabularyHeader(const std::string& path) {
  std::unique_ptr<std::FILE, FileCloser> file(std::fopen(path.c_str(), "rb"));
  if (!file) throw IoError(path + ": cannot open vocabulary file");
  const Header h = ReadCheckedHeader(file.get(), path, nullptr);
  BinaryVocabularyHeader out;
  out.version = static_cast<int>(h.version);
  out.branching = static_cast<int>(h.branching);
  out.levels = static_cast<int>(h.levels);
  out.weighting = static_cast<WeightingType>(h.weighting);
  out.scoring = static_cast<ScoringType>(h.scoring);
  out.num_nodes = h.node_count;
  out.num_words = h.word_count;
  std::fseek(file.get(), static_cast<long>(sizeof(Header) + h.payload_bytes), SEEK_SET);
  if (std::fread(&out.stored_checksum, 1, 8, file.get()) != 8) throw FormatError(path + ": truncated vocabulary file (no checksum)");
  return out;
}

Vocabulary ReadBinaryVocabulary(const std::string& path) {
  std::unique_ptr<std::FILE, FileCloser> file(std::fopen(path.c_str(), "rb"));
  if (!file) throw IoError(path + ": cannot open vocabulary file");
  Reader reader(file.get(), path);
  const Header h = ReadCheckedHeader(file.get(), path, &reader);
  Vocabulary v;
  VocabularyAccess::branching(v) = static_cast<int>(h.branching);
  VocabularyAccess::levels(v) = static_cast<int>(h.levels);
  VocabularyAccess::weighting(v) = static_cast<WeightingType>(h.weighting);
  VocabularyAccess::scoring(v) = static_cast<ScoringType>(h.scoring);
  reader.ReadArray(&VocabularyAccess::descriptors(v), h.node_count);
  reader.ReadArray(&VocabularyAccess::parent(v), h.node_count);
  reader.ReadArray(&VocabularyAccess::first_child(v), h.node_count);
  reader.ReadArray(&VocabularyAccess::child_count(v), h.node_count);
  reader.ReadArray(&VocabularyAccess::node_word(v), h.node_count);
  reader.ReadArray(&VocabularyAccess::word_node(v), h.word_count);
  reader.ReadArray(&VocabularyAccess::word_weight(v), h.word_count);
  const std::uint64_t computed = reader.Checksum();
  std::uint64_t stored = 0;
  if (std::fread(&stored, 1, 8, file.get()) != 8) throw FormatError(path + ": truncated vocabulary file (no checksum)");
  if (stored != computed) throw FormatError(path + ": vocabulary checksum mismatch (corrupt file)");
  VocabularyAccess::Validate(v, path);
  return v;
}

void WriteBinaryVocabulary(const Vocabulary& vocabulary, const std::string& path) {
  Vocabulary& v = const_cast<Vocabulary&>(vocabulary);  // read-only use of the arrays
  Header h{};
  std::memcpy(h.magic, kVocabularyMagic, sizeof(h.magic));
  h.version = kVersion;
  h.descriptor_type = kDescriptorType256;
  h.descriptor_bytes = 32;
  h.branching = static_cast<std::uint32_t>(v.branching());
  h.levels = static_cast<std::uint32_t>(v.levels());
  h.weighting = static_cast<std::uint32_t>(v.weighting());
  h.scoring = static_cast<std::uint32_t>(v.scoring());
  h.node_count = v.num_nodes();
  h.word_count = v.num_words();
  h.payload_bytes = PayloadBytes(h.node_count, h.word_count);
  std::string out;
  ReserveHuge(&out, sizeof(Header) + h.payload_bytes + 8);
  out.append(reinterpret_cast<const char*>(&h), sizeof(h));
  AppendArray(&out, VocabularyAccess::descriptors(v));
  AppendArray(&out, VocabularyAccess::parent(v));
  AppendArray(&out, VocabularyAccess::first_child(v));
  AppendArray(&out, VocabularyAccess::child_count(v));
  AppendArray(&out, VocabularyAccess::node_word(v));
  AppendArray(&out, VocabularyAccess::word_node(v));
  AppendArray(&out, VocabularyAccess::word_weight(v));
  // Hash in the same blocks the reader feeds, so that the two agree.
  Hasher hasher;
  std::size_t offset = 0;
  auto feed = [&](std::size_t bytes) {
    hasher.Update(out.data() + offset, bytes);
    offset += bytes;
  };
  const std::uint64_t n = h.node_count, w = h.word_count;
  feed(sizeof(Header));
  for (std::uint64_t bytes : {n * 32, n * 4, n * 4, n * 2, n * 4, w * 4, w * 8}) {
    feed(bytes);
    feed(Padded(bytes) - bytes);
  }
  const std::uint64_t checksum = hasher.Finish();
  out.append(reinterpret_cast<const char*>(&checksum), sizeof(checksum));
  WriteFileAtomically(path, out);
}

}  // namespace loopdetect::internal
