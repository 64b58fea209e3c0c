// DBoW2 .yml/.yml.gz import/export. PLACEHOLDER: replaced by the full implementation.
#include "loopdetect/errors.h"
#include "loopdetect/vocabulary/vocabulary_access.h"

namespace loopdetect::internal {
Vocabulary ReadDbow2Yaml(const std::string& path) { throw FormatError(path + ": DBoW2 import not implemented yet"); }
void WriteDbow2Yaml(const Vocabulary&, const std::string& path) { throw FormatError(path + ": DBoW2 export not implemented yet"); }
}  // namespace loopdetect::internal
