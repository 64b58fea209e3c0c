// Writes the seed corpus of every fuzz target into OUT/<target>/ (test/fuzz/corpus/ in the
// repository), binary formats with the library's own writers:
//   fuzz_make_corpus OUT SOURCE_DIR
// Small valid files and a few edge cases per target, a few KB each.
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <sstream>
#include <string>
#include <vector>

#include "loopdetect/core/random.h"
#include "loopdetect/core/binary_io.h"
#include "loopdetect/database.h"
#include "loopdetect/hashbow_index.h"
#include "loopdetect/loop_detector.h"
#include "loopdetect/vocabulary.h"
#include "loopdetect/vocabulary/vocabulary_access.h"
#include "test/fuzz/fuzz_fixtures.h"

namespace fs = std::filesystem;
using namespace loopdetect;

namespace {

std::string g_out;

std::string Dir(const std::string& target) {
  const std::string d = g_out + "/" + target;
  fs::create_directories(d);
  return d;
}

void Write(const std::string& target, const std::string& name, const std::string& content) {
  std::ofstream out(Dir(target) + "/" + name, std::ios::binary | std::ios::trunc);
  out.write(content.data(), static_cast<std::streamsize>(content.size()));
}

std::string Read(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

std::string FirstLines(const std::string& path, int lines) {
  std::ifstream in(path);
  std::string line, out;
  for (int i = 0; i < lines && std::getline(in, line); ++i) out += line + "\n";
  return out;
}

Vocabulary Trained() {
  internal::Random rng(5);
  std::vector<std::vector<Descriptor256>> images(6);
  for (auto& image : images)
    for (int i = 0; i < 12; ++i) {
      Descriptor256 d;
      for (auto& w : d.words) w = rng.Next();
      image.push_back(d);
    }
  VocabularyTrainOptions o;
  o.branching = 3;
  o.levels = 2;
  o.num_threads = 1;
  return Vocabulary::Train(images, o);
}

// Saves `v` with the writer chosen by `extension` and returns the file's bytes.
std::string Saved(const Vocabulary& v, const std::string& extension) {
  const std::string path = g_out + "/scratch" + extension;
  v.Save(path);
  std::string bytes = Read(path);
  fs::remove(path);
  return bytes;
}

void Vocabularies() {
  const Vocabulary fuzz = *fuzz::FuzzVocabulary();
  const Vocabulary tiny = internal::MakeSyntheticVocabulary(2, 1, 1);
  const Vocabulary small = internal::MakeSyntheticVocabulary(2, 2, 3);
  const Vocabulary trained = Trained();
  const std::string ldv = Saved(fuzz, ".ldv");
  Write("fuzz_vocabulary_ldv", "k3_l3.ldv", ldv);
  Write("fuzz_vocabulary_ldv", "k2_l1.ldv", Saved(tiny, ".ldv"));
  Write("fuzz_vocabulary_ldv", "trained_k3_l2.ldv", Saved(trained, ".ldv"));
  Write("fuzz_vocabulary_ldv", "truncated_after_header.ldv", ldv.substr(0, 72));
  Write("fuzz_vocabulary_orbvoc", "k3_l3.txt", Saved(fuzz, ".txt"));
  Write("fuzz_vocabulary_orbvoc", "k2_l1.txt", Saved(tiny, ".txt"));
  Write("fuzz_vocabulary_orbvoc", "trained_k3_l2.txt", Saved(trained, ".txt"));
  std::string crlf;
  for (char c : Saved(small, ".txt")) crlf += c == '\n' ? std::string("\r\n") : std::string(1, c);
  Write("fuzz_vocabulary_orbvoc", "k2_l2_crlf.txt", crlf);
  Write("fuzz_vocabulary_orbvoc", "header_only.txt", "10 6 0 0\n");
  Write("fuzz_vocabulary_orbvoc", "float_descriptor.txt", "2 1 0 0\n0 1 0.5 0.25 1\n0 1 0.75 0.5 1\n");
  Write("fuzz_vocabulary_dbow2", "k2_l1.yml", Saved(tiny, ".yml"));
  Write("fuzz_vocabulary_dbow2", "k2_l2.yml", Saved(small, ".yml"));
  Write("fuzz_vocabulary_dbow2", "k2_l1.yml.gz", Saved(tiny, ".yml.gz"));
  Write("fuzz_vocabulary_dbow2", "no_nodes.yml", "%YAML:1.0\n---\nvocabulary:\n   k: 2\n   L: 1\n   scoringType: 0\n   weightingType: 0\n   nodes: []\n   words: []\n");
}

void Databases() {
  auto v = fuzz::FuzzVocabulary();
  const std::string path = g_out + "/scratch.lddb";
  Database empty(v, 1);
  empty.Save(path);
  Write("fuzz_database", "empty.lddb", Read(path));
  Database db(v, 1);
  for (int f = 0; f < 5; ++f) db.Add(fuzz::FuzzFeatures(f % 3, f / 3).descriptors);
  db.Add(std::vector<Descriptor256>{});  // a frame without features
  db.Save(path);
  Write("fuzz_database", "six_frames.lddb", Read(path));
  fs::remove(path);
}

void Checkpoints() {
  auto v = fuzz::FuzzVocabulary();
  const std::string path = g_out + "/scratch.ldck";
  LoopDetector empty(v, fuzz::FuzzDetectorOptions(), {}, fuzz::FuzzIntrinsics());
  empty.Save(path);
  Write("fuzz_checkpoint", "empty.ldck", Read(path));
  LoopDetector detector(v, fuzz::FuzzDetectorOptions(), {}, fuzz::FuzzIntrinsics());
  int loops = 0;
  for (int f = 0; f < 6; ++f) loops += detector.Process(fuzz::FuzzFeatures(f % 3, f / 3), f).status == DetectionStatus::kLoop;
  detector.Save(path);
  Write("fuzz_checkpoint", "six_frames.ldck", Read(path));
  std::cerr << "checkpoint seed: 6 frames, " << loops << " loops\n";
  for (int which = 1; which < fuzz::kFuzzIndexes; ++which) {
    LoopDetector other(fuzz::FuzzIndex(which), fuzz::FuzzDetectorOptions(), {}, fuzz::FuzzIntrinsics());
    for (int f = 0; f < 6; ++f) other.Process(fuzz::FuzzFeatures(f % 3, f / 3), f);
    other.Save(path);
    Write("fuzz_checkpoint", which == 1 ? "six_frames_hashbow.ldck" : "six_frames_hbst.ldck", Read(path));
  }
  fs::remove(path);
}

void TextFormats(const std::string& source) {
  for (const char* name : {"sample.yaml", "kitti05.yaml", "newcollege.yaml", "stlucia.yaml"})
    Write("fuzz_config", name, Read(source + "/config/" + name));
  Write("fuzz_config", "empty.yaml", "");
  Write("fuzz_config", "problems.yaml", "detector:\n  alpha: high\n  no_such_key: 1\n  k: [1, 2]\nvocabulary:\n  levels: -3\n");
  Write("fuzz_config", "folder.yaml",
        "dataset:\n  type: folder\n  root: \"images dir/\"\n  poses_file: poses.csv\n  pose_format: csv\n  times_file: t.txt\n"
        "  csv_x_column: 1\nverification:\n  method: exhaustive\n  ratio: 0.8\nrun:\n  pipelined: false\n");
  Write("fuzz_config", "overrides.txt", "detector.alpha=0.5\nrun.pipelined=off\nvocabulary.seed=3\ndataset.root=/x y\n");

  const std::string poses = FirstLines(source + "/data/kitti_demo/poses/00.txt", 4);
  Write("fuzz_kitti_poses", "kitti00.txt", poses);
  Write("fuzz_kitti_poses", "nan_and_crlf.txt", "1 0 0 nan 0 1 0 0 0 0 1 0\r\n1 0 0 1e-3 0 1 0 2 0 0 1 -3.5\r\n");
  Write("fuzz_kitti_poses", "eleven_numbers.txt", "1 0 0 0 0 1 0 0 0 0 1\n");

  Write("fuzz_tum_trajectory", "tum.txt",
        "# timestamp tx ty tz qx qy qz qw\n1305031102.175304 1.3405 0.6266 1.6575 0.6574 0.6126 -0.2949 -0.3248\n"
        "1305031102.211214 1.3303 0.6256 1.6464 0.6579 0.6161 -0.2932 -0.3189\n");
  Write("fuzz_tum_trajectory", "decreasing.txt", "2 0 0 0 0 0 0 1\n1 0 0 0 0 0 0 1\n");

  Write("fuzz_times", "times.txt", FirstLines(source + "/data/kitti_demo/sequences/00/times.txt", 8));
  Write("fuzz_times", "edge.txt", "0\n1e-3\n+2.5\n# comment\n\n3E2\n");
  Write("fuzz_times", "not_increasing.txt", "0.0\n0.1\n0.1\n");

  Write("fuzz_csv_positions", "time_x_y_z.csv", std::string(1, '\x30') + "time,x,y,z\n0,1,2,3\n0.1,1.5,2.5,3\n0.2,nan,nan,nan\n");
  Write("fuzz_csv_positions", "latlon.csv", std::string(1, '\x04') + "-27.5,153.0\n-27.50001,153.00002\nnan,nan\n");
  Write("fuzz_csv_positions", "spaces.csv", std::string(1, '\x01') + "1 2\n3\t4\n");

  Write("fuzz_newcollege_coordinates", "coordinates.txt",
        std::string(1, '\0') + "0001.jpg 620391.4 5736271.2\n0002.jpg 620391.4 5736271.2\n0003.jpg NaN NaN\n0005.jpg 620395 5736274\n");
  Write("fuzz_newcollege_coordinates", "left_with_problems.txt", std::string(1, '\1') + "0001.jpg 1 2\n0001.jpg 3 4\nimage.png 1 2\n");
}

}  // namespace

// fuzz_hashbow: byte 0 even + a bits file; byte 0 odd + an index body (options as in the target).
void HashBow() {
  const std::string path = g_out + "/scratch.ldhb";
  SaveHashBowBits(RandomHashBowBits(8, 2, 1), path);
  Write("fuzz_hashbow", "bits_8x2.ldhb", std::string(1, '\0') + Read(path));
  fs::remove(path);
  HashBowOptions o;
  o.bits = 8;
  o.num_tables = 2;
  o.group_bits = 3;
  auto index = MakeHashBowIndex(o);
  internal::BinaryWriter empty;
  index->Serialize(&empty);
  Write("fuzz_hashbow", "empty_body", std::string(1, '\1') + empty.buffer());
  for (int f = 0; f < 5; ++f) index->Add(index->Describe(fuzz::FuzzFeatures(f % 3, f / 3).descriptors));
  index->Add(index->Describe({}));  // a frame without features
  internal::BinaryWriter six;
  index->Serialize(&six);
  Write("fuzz_hashbow", "six_frames_body", std::string(1, '\1') + six.buffer());
}

int main(int argc, char** argv) {
  if (argc != 3) {
    std::cerr << "usage: fuzz_make_corpus OUT SOURCE_DIR\n";
    return 2;
  }
  g_out = argv[1];
  fs::create_directories(g_out);
  Vocabularies();
  Databases();
  Checkpoints();
  HashBow();
  TextFormats(argv[2]);
  return 0;
}
