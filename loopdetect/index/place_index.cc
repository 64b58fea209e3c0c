#include "loopdetect/place_index.h"
#include "loopdetect/place_index_options.h"

#include <sstream>

#include "loopdetect/core/names.h"
#include "loopdetect/errors.h"
#include "loopdetect/vocabulary_tree_index.h"

namespace loopdetect {

std::string ToString(IndexMethod method) {
  switch (method) {
    case IndexMethod::kVocabularyTree: return "vocabulary_tree";
    case IndexMethod::kHashBow: return "hashbow";
    case IndexMethod::kHbst: return "hbst";
  }
  return "unknown";
}

IndexedFrame PlaceIndex::DescribeFeatures(const Features& features) const {
  if (!features.orb())
    throw InvalidArgumentError("index method " + ToString(method()) + " takes 256-bit ORB descriptors, got " +
                               DescribeKind(features.kind, features.width) + " descriptors (use vocabulary_tree with a vocabulary of that kind)");
  return Describe(features.descriptors);
}

IndexMethod ParseIndexMethod(const std::string& name) {
  const std::string n = internal::CanonicalName(name);
  if (n == "vocabulary_tree") return IndexMethod::kVocabularyTree;
  if (n == "hashbow") return IndexMethod::kHashBow;
  if (n == "hbst") return IndexMethod::kHbst;
  throw InvalidArgumentError("unknown index method '" + name + "' (valid: vocabulary_tree, hashbow, hbst)");
}

void PlaceIndexOptions::Check() const {
  std::string errors;
  if (method != IndexMethod::kVocabularyTree && method != IndexMethod::kHashBow && method != IndexMethod::kHbst)
    errors += " method is not an IndexMethod value;";
  // Each method's Check lists "what: a; b; ...": re-listed as "prefix.a; prefix.b; ...".
  auto check = [&](const char* prefix, auto&& f) {
    try {
      f();
    } catch (const InvalidArgumentError& e) {
      const std::string what = e.what();
      const std::size_t colon = what.find(':');
      std::stringstream parts(colon == std::string::npos ? what : what.substr(colon + 1));
      std::string part;
      while (std::getline(parts, part, ';')) {
        const std::size_t first = part.find_first_not_of(' ');
        if (first != std::string::npos) errors += std::string(" ") + prefix + "." + part.substr(first) + ";";
      }
    }
  };
  check("hashbow", [&] { hashbow.Check(); });
  check("hbst", [&] { hbst.Check(); });
  if (!errors.empty()) throw InvalidArgumentError("invalid index options:" + errors);
}

std::unique_ptr<PlaceIndex> MakePlaceIndex(const PlaceIndexOptions& options, std::shared_ptr<const Vocabulary> vocabulary,
                                           int direct_index_levels_up) {
  options.Check();
  switch (options.method) {
    case IndexMethod::kVocabularyTree:
      if (!vocabulary) throw InvalidArgumentError("index method vocabulary_tree needs a vocabulary");
      return std::make_unique<VocabularyTreeIndex>(std::move(vocabulary), direct_index_levels_up);
    case IndexMethod::kHashBow:
      return MakeHashBowIndex(options.hashbow);
    case IndexMethod::kHbst:
      return MakeHbstIndex(options.hbst);
  }
  throw InvalidArgumentError("index method " + ToString(options.method) + " is not built");
}

}  // namespace loopdetect
