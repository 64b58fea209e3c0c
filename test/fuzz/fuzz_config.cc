// libFuzzer target: the YAML run configuration (LoadRunConfig) and the --set overrides
// (MakeRunConfig, one "key=value" per input line). A configuration that loads must also survive
// the round trip through ConfigToYaml (the config.yaml every run writes): read back, it gives
// the same YAML.
#include <cstdint>
#include <cstdlib>
#include <string>
#include <vector>

#include "loopdetect/config.h"
#include "test/fuzz/fuzz_util.h"

namespace {

void RoundTrip(const loopdetect::RunConfig& config) {
  const std::string yaml = loopdetect::ConfigToYaml(config);
  const std::string path = loopdetect::fuzz::WriteInput(yaml.data(), yaml.size(), "roundtrip.yaml");
  const loopdetect::RunConfig again = loopdetect::LoadRunConfig(path);
  if (loopdetect::ConfigToYaml(again) != yaml) std::abort();
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace loopdetect;
  const std::string text(reinterpret_cast<const char*>(data), size);
  const std::string path = fuzz::WriteInput(data, size, "config.yaml");
  fuzz::ExpectOnlyTypedErrors([&] { RoundTrip(LoadRunConfig(path)); });
  std::vector<std::string> overrides;
  for (std::size_t begin = 0; begin < text.size() && overrides.size() < 16;) {
    std::size_t end = text.find('\n', begin);
    if (end == std::string::npos) end = text.size();
    overrides.push_back(text.substr(begin, end - begin));
    begin = end + 1;
  }
  fuzz::ExpectOnlyTypedErrors([&] { RoundTrip(MakeRunConfig(overrides)); });
  return 0;
}
