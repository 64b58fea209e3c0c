#include "tools/benchmark_config.h"

#include <filesystem>
#include <set>

#include <yaml-cpp/yaml.h>

#include "loopdetect/config.h"
#include "loopdetect/core/names.h"
#include "loopdetect/errors.h"
#include "loopdetect/place_index.h"

namespace loopdetect::cli {
namespace {
namespace fs = std::filesystem;

// Problems of one file, each "line N: ...".
class Problems {
 public:
  void Add(const YAML::Node& at, const std::string& what) { list.push_back("line " + std::to_string(at.Mark().line + 1) + ": " + what); }
  std::vector<std::string> list;
};

// Reads the scalar `key` of `map` into *value when present; a problem when it does not convert.
template <typename T>
void Get(const YAML::Node& map, const std::string& key, const std::string& where, T* value, Problems* problems) {
  const YAML::Node node = map[key];
  if (!node) return;
  if (!node.IsScalar()) {
    problems->Add(node, where + "." + key + ": expected a single value");
    return;
  }
  try {
    *value = node.as<T>();
  } catch (const YAML::Exception&) {
    problems->Add(node, where + "." + key + ": '" + node.Scalar() + "' is not a valid value");
  }
}

void CheckKeys(const YAML::Node& map, const std::set<std::string>& known, const std::string& where, Problems* problems) {
  for (const auto& item : map) {
    const std::string key = item.first.IsScalar() ? item.first.Scalar() : "?";
    if (!known.count(key)) {
      std::string valid;
      for (const std::string& k : known) valid += (valid.empty() ? "" : ", ") + k;
      problems->Add(item.first, where + "." + key + ": unknown key (valid: " + valid + ")");
    }
  }
}

std::string Resolve(const std::string& base, const std::string& path) {
  if (path.empty() || fs::path(path).is_absolute()) return path;
  return (fs::path(base) / path).lexically_normal().string();
}

void ReadDataset(const YAML::Node& node, std::size_t i, const std::string& base, BenchmarkConfig* config, Problems* problems) {
  const std::string where = "datasets[" + std::to_string(i) + "]";
  if (!node.IsMap()) {
    problems->Add(node, where + ": expected a mapping {name: ..., type: ..., ...}");
    return;
  }
  CheckKeys(node, {"name", "type", "images", "groups", "gt", "root", "sequence", "radius_m", "min_gap_s", "min_travel_m", "dislocal_s",
                   "stride", "max_frames", "vocabulary"},
            where, problems);
  BenchmarkDataset d;
  d.line = node.Mark().line + 1;
  Get(node, "name", where, &d.name, problems);
  Get(node, "type", where, &d.type, problems);
  Get(node, "images", where, &d.images, problems);
  Get(node, "groups", where, &d.groups, problems);
  Get(node, "gt", where, &d.gt, problems);
  Get(node, "root", where, &d.root, problems);
  Get(node, "sequence", where, &d.sequence, problems);
  Get(node, "radius_m", where, &d.ground_truth.radius_m, problems);
  Get(node, "min_gap_s", where, &d.ground_truth.min_gap_s, problems);
  Get(node, "min_travel_m", where, &d.ground_truth.min_travel_m, problems);
  Get(node, "dislocal_s", where, &d.dislocal_s, problems);
  Get(node, "stride", where, &d.stride, problems);
  Get(node, "max_frames", where, &d.max_frames, problems);
  if (const YAML::Node v = node["vocabulary"]) {
    if (!v.IsMap()) {
      problems->Add(v, where + ".vocabulary: expected {file: F} or {k: 10, levels: 4, seed: 0, step: 1}");
    } else {
      CheckKeys(v, {"file", "k", "levels", "seed", "step", "mini_batch", "mini_batch_iterations", "scoring"}, where + ".vocabulary", problems);
      Get(v, "file", where + ".vocabulary", &d.vocabulary_file, problems);
      Get(v, "k", where + ".vocabulary", &d.vocabulary_k, problems);
      Get(v, "levels", where + ".vocabulary", &d.vocabulary_levels, problems);
      Get(v, "seed", where + ".vocabulary", &d.vocabulary_seed, problems);
      Get(v, "step", where + ".vocabulary", &d.vocabulary_step, problems);
      Get(v, "mini_batch", where + ".vocabulary", &d.vocabulary_mini_batch, problems);
      Get(v, "mini_batch_iterations", where + ".vocabulary", &d.vocabulary_mini_batch_iterations, problems);
      Get(v, "scoring", where + ".vocabulary", &d.vocabulary_scoring, problems);
      try {
        ParseScoring(d.vocabulary_scoring);
      } catch (const InvalidArgumentError& e) {
        problems->Add(v, where + ".vocabulary.scoring: " + e.what());
      }
      if (d.vocabulary_step < 1) problems->Add(v, where + ".vocabulary.step: must be >= 1");
      if (d.vocabulary_mini_batch < 0) problems->Add(v, where + ".vocabulary.mini_batch: must be >= 0 (0 = Lloyd's iterations)");
      if (d.vocabulary_mini_batch_iterations < 1) problems->Add(v, where + ".vocabulary.mini_batch_iterations: must be >= 1");
    }
  }
  if (d.name.empty()) problems->Add(node, where + ": no name");
  if (d.type.empty()) problems->Add(node, where + ": no type (groups, ukbench, holidays, oxford, paris, kitti)");
  d.images = Resolve(base, d.images);
  d.groups = Resolve(base, d.groups);
  d.gt = Resolve(base, d.gt);
  d.root = Resolve(base, d.root);
  d.vocabulary_file = Resolve(base, d.vocabulary_file);
  config->datasets.push_back(d);
}

void ReadMethod(const YAML::Node& node, std::size_t i, BenchmarkConfig* config, Problems* problems) {
  const std::string where = "methods[" + std::to_string(i) + "]";
  BenchmarkMethod m;
  if (node.IsScalar()) {
    m.method = node.Scalar();
  } else if (node.IsMap()) {
    CheckKeys(node, {"name", "method", "set"}, where, problems);
    Get(node, "name", where, &m.name, problems);
    Get(node, "method", where, &m.method, problems);
    if (const YAML::Node sets = node["set"]) {
      if (!sets.IsSequence()) {
        problems->Add(sets, where + ".set: expected a list of index.KEY=VALUE");
      } else {
        for (const YAML::Node& s : sets) {
          if (!s.IsScalar()) {
            problems->Add(s, where + ".set: expected index.KEY=VALUE");
            continue;
          }
          m.sets.push_back(s.Scalar());
        }
      }
    }
  } else {
    problems->Add(node, where + ": expected a method name or {name, method, set}");
    return;
  }
  if (m.method == kBallTreeMethod) {
    if (!m.sets.empty()) problems->Add(node, where + ": ball_tree takes no set: (it ranks the vocabulary's bags by a ball tree)");
  } else {
    try {
      m.method = ToString(ParseIndexMethod(m.method));
    } catch (const InvalidArgumentError& e) {
      problems->Add(node, where + ": " + e.what() + " (or ball_tree)");
      return;
    }
  }
  if (m.name.empty()) m.name = m.method;
  config->methods.push_back(m);
}

void ReadFeatures(const YAML::Node& node, std::size_t i, const std::string& base, BenchmarkConfig* config, Problems* problems) {
  const std::string where = "features[" + std::to_string(i) + "]";
  BenchmarkFeatures f;
  if (node.IsScalar()) {
    f.type = node.Scalar();
  } else if (node.IsMap()) {
    CheckKeys(node, {"name", "type", "num_features", "model", "layout", "input_width", "input_height", "clahe", "equalize"}, where, problems);
    Get(node, "name", where, &f.name, problems);
    Get(node, "type", where, &f.type, problems);
    Get(node, "num_features", where, &f.num_features, problems);
    Get(node, "model", where, &f.model, problems);
    Get(node, "layout", where, &f.layout, problems);
    Get(node, "input_width", where, &f.input_width, problems);
    Get(node, "input_height", where, &f.input_height, problems);
    Get(node, "clahe", where, &f.clahe, problems);
    Get(node, "equalize", where, &f.equalize, problems);
  } else {
    problems->Add(node, where + ": expected {type: orb, ...}");
    return;
  }
  f.type = internal::CanonicalName(f.type);
  if (f.type.empty()) problems->Add(node, where + ": no type");
  if (f.name.empty()) f.name = f.type;
  f.model = Resolve(base, f.model);
  config->features.push_back(f);
}

template <typename T>
void CheckUniqueNames(const std::vector<T>& items, const std::string& what, const std::string& path, Problems* problems) {
  std::set<std::string> seen;
  for (const T& item : items)
    if (!seen.insert(item.name).second) problems->list.push_back(what + " name '" + item.name + "' is used twice (" + path + ")");
}

}  // namespace

BenchmarkConfig LoadBenchmarkConfig(const std::string& path) {
  std::error_code ec;
  if (!fs::is_regular_file(path, ec)) throw IoError(path + ": no such file (benchmark configuration)");
  YAML::Node root;
  try {
    root = YAML::LoadFile(path);
  } catch (const YAML::Exception& e) {
    throw ConfigError(path, {"line " + std::to_string(e.mark.line + 1) + ": YAML syntax error: " + e.msg});
  }
  if (!root.IsMap()) throw ConfigError(path, {"expected a mapping with datasets:, methods:, features:"});
  const std::string base = fs::path(path).parent_path().string();
  Problems problems;
  BenchmarkConfig config;
  CheckKeys(root, {"datasets", "methods", "features", "threads", "max_k"}, "benchmark", &problems);
  Get(root, "threads", "benchmark", &config.threads, &problems);
  Get(root, "max_k", "benchmark", &config.max_k, &problems);
  if (config.max_k < 10) problems.list.push_back("benchmark.max_k: must be >= 10 (recall@10 is a column)");
  if (config.threads < 0) problems.list.push_back("benchmark.threads: must be >= 0 (0 = every core)");
  const char* sections[] = {"datasets", "methods", "features"};
  for (const char* section : sections) {
    const YAML::Node list = root[section];
    if (!list || !list.IsSequence() || list.size() == 0) {
      problems.list.push_back(std::string(section) + ": missing or not a non-empty list");
      continue;
    }
    for (std::size_t i = 0; i < list.size(); ++i) {
      if (std::string(section) == "datasets") ReadDataset(list[i], i, base, &config, &problems);
      if (std::string(section) == "methods") ReadMethod(list[i], i, &config, &problems);
      if (std::string(section) == "features") ReadFeatures(list[i], i, base, &config, &problems);
    }
  }
  CheckUniqueNames(config.datasets, "dataset", path, &problems);
  CheckUniqueNames(config.methods, "method", path, &problems);
  CheckUniqueNames(config.features, "features", path, &problems);
  if (!problems.list.empty()) throw ConfigError(path, problems.list);
  return config;
}

}  // namespace loopdetect::cli
