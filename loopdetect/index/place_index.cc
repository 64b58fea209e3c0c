#include "loopdetect/place_index.h"

#include <cctype>

#include "loopdetect/errors.h"

namespace loopdetect {

std::string ToString(IndexMethod method) {
  switch (method) {
    case IndexMethod::kVocabularyTree: return "vocabulary_tree";
    case IndexMethod::kHashBow: return "hashbow";
    case IndexMethod::kHbst: return "hbst";
  }
  return "unknown";
}

IndexMethod ParseIndexMethod(const std::string& name) {
  std::string n = name;
  for (char& c : n) c = c == '-' ? '_' : static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  if (n == "vocabulary_tree") return IndexMethod::kVocabularyTree;
  if (n == "hashbow") return IndexMethod::kHashBow;
  if (n == "hbst") return IndexMethod::kHbst;
  throw InvalidArgumentError("unknown index method '" + name + "' (valid: vocabulary_tree, hashbow, hbst)");
}

}  // namespace loopdetect
