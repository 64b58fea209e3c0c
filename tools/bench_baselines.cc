#include "tools/bench_baselines.h"

#include <cstring>
#include <fstream>
#include <sstream>

#include "loopdetect/errors.h"

namespace loopdetect::bench {

PointerTreeVocabulary::PointerTreeVocabulary(const Vocabulary& v) {
  for (NodeId n = 0; n < v.num_nodes(); ++n) {
    auto node = std::make_unique<Node>();
    for (int c = 0; c < v.num_children(n); ++c) node->children.push_back(v.first_child(n) + static_cast<NodeId>(c));
    node->descriptor = std::make_unique<std::uint8_t[]>(32);
    v.node_descriptor(n).ToBytes(node->descriptor.get());
    node->word = v.word_of_node(n);
    if (node->word != kNoWord) node->weight = v.word_weight(node->word);
    nodes_.push_back(std::move(node));
  }
}

std::map<WordId, double> PointerTreeVocabulary::Transform(const std::vector<Descriptor256>& descriptors) const {
  std::map<WordId, double> bow;
  for (const Descriptor256& d : descriptors) {
    std::uint8_t bytes[32];
    d.ToBytes(bytes);
    const Node* node = nodes_[0].get();
    while (!node->children.empty()) {
      int best = -1;
      std::uint32_t best_id = 0;
      for (std::uint32_t id : node->children) {
        // DBoW2's FORB::distance: 32-bit words, bit-twiddling popcount.
        const auto* pa = reinterpret_cast<const std::uint32_t*>(nodes_[id]->descriptor.get());
        std::uint32_t b32[8];
        std::memcpy(b32, bytes, 32);
        int dist = 0;
        for (int i = 0; i < 8; ++i) {
          std::uint32_t v = pa[i] ^ b32[i];
          v = v - ((v >> 1) & 0x55555555);
          v = (v & 0x33333333) + ((v >> 2) & 0x33333333);
          dist += static_cast<int>((((v + (v >> 4)) & 0xF0F0F0F) * 0x1010101) >> 24);
        }
        if (best < 0 || dist < best) {
          best = dist;
          best_id = id;
        }
      }
      node = nodes_[best_id].get();
    }
    if (node->weight > 0) bow[node->word] += node->weight;
  }
  double norm = 0.0;
  for (const auto& [w, v] : bow) norm += v;
  for (auto& [w, v] : bow) v /= norm;
  return bow;
}

std::size_t ParseOrbVocWithStreams(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw IoError(path + ": cannot open");
  std::string line;
  std::getline(in, line);
  std::size_t nodes = 0;
  struct ParsedNode {
    int parent;
    bool leaf;
    std::vector<int> descriptor;
    double weight;
  };
  std::vector<ParsedNode> parsed;
  while (std::getline(in, line)) {
    std::stringstream ss(line);
    ParsedNode node;
    int leaf = 0;
    ss >> node.parent >> leaf;
    node.leaf = leaf != 0;
    node.descriptor.resize(32);
    for (int i = 0; i < 32; ++i) ss >> node.descriptor[i];
    ss >> node.weight;
    parsed.push_back(std::move(node));
    ++nodes;
  }
  return nodes;
}

std::size_t ReadAllBytes(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw IoError(path + ": cannot open");
  in.seekg(0, std::ios::end);
  const auto size = static_cast<std::size_t>(in.tellg());
  in.seekg(0);
  std::string buffer(size, '\0');
  in.read(buffer.data(), static_cast<std::streamsize>(size));
  return static_cast<std::size_t>(in.gcount());
}

}  // namespace loopdetect::bench
