// ORB-SLAM2 ORBvoc.txt import/export. PLACEHOLDER: replaced by the full implementation.
#include "loopdetect/errors.h"
#include "loopdetect/vocabulary/vocabulary_access.h"

namespace loopdetect::internal {
Vocabulary ReadOrbVocText(const std::string& path) { throw FormatError(path + ": ORBvoc text import not implemented yet"); }
void WriteOrbVocText(const Vocabulary&, const std::string& path) { throw FormatError(path + ": ORBvoc text export not implemented yet"); }
}  // namespace loopdetect::internal
