// The tool under failure: interrupted runs resumed from a checkpoint, determinism, and bad input
// (images, poses, times, configs, vocabularies, output folders, a full disk), each with the exact
// exit code and message, and with nothing that was saved before lost.
#include <signal.h>
#include <sys/mount.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <functional>
#include <map>
#include <sstream>
#include <string>
#include <thread>

#include <gtest/gtest.h>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "test/cli_util.h"
#include "test/fixture_util.h"
#include "test/test_util.h"

namespace loopdetect {
namespace {

namespace fs = std::filesystem;
using test::CountLines;
using test::Outcome;
using test::RunCli;
using test::Slurp;

const std::string kSource = LOOPDETECT_SOURCE_DIR;
const std::string kDemo = kSource + "/data/kitti_demo";

bool Has(const Outcome& o, const std::string& part) { return o.output.find(part) != std::string::npos; }

std::string Lines(const std::string& path, int count) {
  std::ifstream in(path);
  std::string line, out;
  for (int i = 0; i < count && std::getline(in, line); ++i) out += line + "\n";
  return out;
}

// A KITTI-layout copy of the first `frames` demo frames under `dir`/kitti (sequence 00), each
// image passed through `image` (which may change it) before it is written. Returns the root.
// Called again with more frames, it extends the sequence.
std::string MakeKitti(const test::TempDir& dir, int frames, const std::function<void(int, cv::Mat*)>& image = {}) {
  const std::string root = dir.file("kitti");
  const std::string seq = root + "/sequences/00";
  fs::create_directories(seq + "/image_0");
  fs::create_directories(root + "/poses");
  fs::copy_file(kDemo + "/sequences/00/calib.txt", seq + "/calib.txt", fs::copy_options::overwrite_existing);
  test::WriteText(seq + "/times.txt", Lines(kDemo + "/sequences/00/times.txt", frames));
  test::WriteText(root + "/poses/00.txt", Lines(kDemo + "/poses/00.txt", frames));
  for (int k = 0; k < frames; ++k) {
    char name[32];
    std::snprintf(name, sizeof(name), "/%06d.png", k);
    if (!image) {
      fs::copy_file(kDemo + "/sequences/00/image_0" + name, seq + "/image_0" + name, fs::copy_options::overwrite_existing);
      continue;
    }
    cv::Mat m = cv::imread(kDemo + "/sequences/00/image_0" + name, cv::IMREAD_GRAYSCALE);
    image(k, &m);
    cv::imwrite(seq + "/image_0" + name, m);
  }
  return root;
}

std::string ImagePath(const std::string& root, int k) {
  char name[32];
  std::snprintf(name, sizeof(name), "%06d.png", k);
  return root + "/sequences/00/image_0/" + name;
}

// A config for a small KITTI copy: vocabulary trained on every frame, k = 6, L = 3.
std::string SmallConfig(const test::TempDir& dir, const std::string& root, const std::string& extra = "") {
  const std::string path = dir.file("small.yaml");
  test::WriteText(path, "dataset:\n  type: kitti\n  root: " + root + "\n  sequence: \"00\"\nvocabulary:\n  k: 6\n  levels: 3\n"
                        "  train_step: 1\n" + extra);
  return path;
}

std::string DemoRun(const std::string& out, const std::string& more = "") {
  return "run --config " + kSource + "/config/sample.yaml --out " + out + " " + more;
}

// --- persistence ---------------------------------------------------------------------------

// Kills a run after its checkpoint at frame 100 and resumes it; `flags` are added to both runs.
// Returns the size of the last checkpoint per frame it holds, bytes.
double ExpectKilledRunResumesExactly(const std::vector<std::string>& flags) {
  test::TempDir dir;
  const Outcome reference = RunCli(DemoRun(dir.file("reference")));
  EXPECT_EQ(reference.exit_code, 0) << reference.output;

  // Start, wait for the checkpoint at frame 50 and the one at 100 (their loops.csv has 101
  // lines), then kill -9 while frames after 100 are processed.
  const std::string out = dir.file("interrupted");
  std::vector<std::string> command = {"run", "--config", kSource + "/config/sample.yaml", "--out", out, "--checkpoint-every", "50"};
  command.insert(command.end(), flags.begin(), flags.end());
  std::string extra;
  for (const std::string& f : flags) extra += " " + f;
  const pid_t pid = test::SpawnCli(command, dir.file("interrupted.log"));
  EXPECT_GT(pid, 0);
  if (pid <= 0) return 0.0;
  bool seen_first = false;
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::minutes(5);
  while (std::chrono::steady_clock::now() < deadline) {
    if (fs::exists(out + "/checkpoint.ldck")) seen_first = true;
    if (seen_first && CountLines(Slurp(out + "/loops.csv")) >= 101) break;
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
  }
  EXPECT_EQ(::kill(pid, SIGKILL), 0);
  int status = 0;
  EXPECT_EQ(::waitpid(pid, &status, 0), pid);
  EXPECT_TRUE(WIFSIGNALED(status)) << "the run ended before it was killed: " << Slurp(dir.file("interrupted.log"));
  const std::uintmax_t checkpoint_bytes = fs::file_size(out + "/checkpoint.ldck");
  EXPECT_TRUE(seen_first);
  const std::size_t saved_rows = CountLines(Slurp(out + "/loops.csv")) - 1;
  EXPECT_GE(saved_rows, 100u);
  EXPECT_LT(saved_rows, 413u);
  EXPECT_FALSE(fs::exists(out + "/metrics.json"));  // the run never finished

  const Outcome resumed = RunCli(DemoRun(out, "--checkpoint-every 50 --resume" + extra));
  EXPECT_EQ(resumed.exit_code, 0) << resumed.output;
  EXPECT_TRUE(Has(resumed, "resume: " + std::to_string(saved_rows) + " frames from " + out + "/checkpoint.ldck"))
      << resumed.output;
  // config/sample.yaml names the shipped vocabulary, so the resumed run loads that file again.
  const std::string expected = Slurp(dir.file("reference/loops.csv"));
  EXPECT_EQ(CountLines(expected), 414u);
  EXPECT_EQ(Slurp(out + "/loops.csv"), expected);
  EXPECT_EQ(Slurp(out + "/metrics.json"), Slurp(dir.file("reference/metrics.json")));
  EXPECT_EQ(CountLines(Slurp(out + "/frame_times.csv")), 414u);

  // A resumed finished run has nothing left to do and writes the same again.
  const Outcome again = RunCli(DemoRun(out, "--resume" + extra));
  EXPECT_EQ(again.exit_code, 0) << again.output;
  EXPECT_TRUE(Has(again, "continuing at frame 413 of 413")) << again.output;
  EXPECT_EQ(Slurp(out + "/loops.csv"), expected);
  return static_cast<double>(checkpoint_bytes) / static_cast<double>(saved_rows);
}

TEST(CliCheckpoint, KilledRunResumedFromItsCheckpointWritesTheUninterruptedLoopsCsv) {
  const double full = ExpectKilledRunResumesExactly({});
  // Without features (extracted again from the images on resume): the same loops.csv, and the
  // checkpoint at least 3x smaller per frame.
  const double compact = ExpectKilledRunResumesExactly({"--compact-checkpoints"});
  EXPECT_GT(compact, 0.0);
  EXPECT_LT(3 * compact, full) << compact << " vs " << full;
}

TEST(CliCheckpoint, ResumeRefusesAnotherConfigurationAMissingCheckpointAndAnotherVocabulary) {
  test::TempDir dir;
  const std::string root = MakeKitti(dir, 24);
  const std::string config = SmallConfig(dir, root);
  const std::string out = dir.file("out");
  Outcome o = RunCli("run --config " + config + " --out " + out + " --resume");
  EXPECT_EQ(o.exit_code, 1) << o.output;
  EXPECT_TRUE(Has(o, "error: " + out + "/checkpoint.ldck: no checkpoint to resume from")) << o.output;

  ASSERT_EQ(RunCli("run --config " + config + " --out " + out + " --checkpoint-every 10").exit_code, 0);
  const std::string checkpoint = Slurp(out + "/checkpoint.ldck");
  o = RunCli("run --config " + config + " --out " + out + " --resume --set detector.alpha=0.4");
  EXPECT_EQ(o.exit_code, 2) << o.output;
  EXPECT_TRUE(Has(o, "--resume: the configuration differs from the interrupted run's (" + out + "/config.yaml)")) << o.output;
  EXPECT_TRUE(Has(o, "detector.alpha was 0.29999999999999999, now 0.40000000000000002")) << o.output;
  // run.* keys say how to run, not what: they may change.
  o = RunCli("run --config " + config + " --out " + out + " --resume --set run.pipelined=false --set run.threads=1");
  EXPECT_EQ(o.exit_code, 0) << o.output;

  // The vocabulary the interrupted run trained, replaced by another one: the checkpoint refuses it.
  ASSERT_EQ(RunCli("vocab train --images " + root + "/sequences/00/image_0 --k 4 --levels 3 --out " + out + "/vocabulary.ldv").exit_code, 0);
  o = RunCli("run --config " + config + " --out " + out + " --resume");
  EXPECT_EQ(o.exit_code, 1) << o.output;
  EXPECT_TRUE(Has(o, out + "/checkpoint.ldck: made by another index (saved: 'vocabulary_tree vocabulary=")) << o.output;
  EXPECT_EQ(Slurp(out + "/checkpoint.ldck"), checkpoint);  // a refused resume changes nothing
}

// Disk full while a checkpoint is saved (simulated with a file-size limit, so that the write
// fails with EFBIG as it would with ENOSPC): the run fails with exit 1 and the message, and the
// previous checkpoint stays as it was, byte for byte. The sequence grows between the two runs
// (as a live recording does): the resumed run continues where the checkpoint ends.
// A run without checkpoints into the folder of one with checkpoints removes the old checkpoint:
// it would pair with the new config.yaml, and --resume would rebuild the old run's loops.
TEST(CliCheckpoint, ALaterRunWithoutCheckpointsRemovesTheEarlierCheckpoint) {
  test::TempDir dir;
  const std::string out = dir.file("out");
  ASSERT_EQ(RunCli(DemoRun(out, "--checkpoint-every 100")).exit_code, 0);
  ASSERT_TRUE(fs::exists(out + "/checkpoint.ldck"));
  ASSERT_EQ(RunCli(DemoRun(out, "--set detector.alpha=0.5")).exit_code, 0);
  EXPECT_FALSE(fs::exists(out + "/checkpoint.ldck"));
  const Outcome o = RunCli(DemoRun(out, "--set detector.alpha=0.5 --resume"));
  EXPECT_EQ(o.exit_code, 1) << o.output;
  EXPECT_TRUE(Has(o, "error: " + out + "/checkpoint.ldck: no checkpoint to resume from")) << o.output;
}

TEST(CliCheckpoint, AFailedCheckpointSaveLeavesThePreviousCheckpointIntact) {
  test::TempDir dir;
  const std::string root = MakeKitti(dir, 20);
  ASSERT_EQ(RunCli("vocab train --images " + root + "/sequences/00/image_0 --k 6 --levels 3 --out " + dir.file("v.ldv")).exit_code, 0);
  const std::string config = SmallConfig(dir, root, "  file: " + dir.file("v.ldv") + "\n");
  const std::string out = dir.file("out");
  Outcome o = RunCli("run --config " + config + " --out " + out + " --checkpoint-every 20");
  ASSERT_EQ(o.exit_code, 0) << o.output;
  const std::string before = Slurp(out + "/checkpoint.ldck");
  const std::string loops_before = Slurp(out + "/loops.csv");
  ASSERT_GT(before.size(), 100000u);

  MakeKitti(dir, 60);
  // The checkpoint at frame 40 is about twice the one at 20: over the limit (/bin/sh's ulimit -f
  // counts 512-byte blocks; SIGXFSZ ignored, the write fails with EFBIG instead).
  const std::string limit_blocks = std::to_string(before.size() * 3 / 2 / 512);
  o = RunCli("run --config " + config + " --out " + out + " --checkpoint-every 20 --resume",
             "trap '' XFSZ; ulimit -f " + limit_blocks + ";");
  EXPECT_EQ(o.exit_code, 1) << o.output;
  EXPECT_TRUE(Has(o, "resume: 20 frames from " + out + "/checkpoint.ldck, continuing at frame 20 of 60")) << o.output;
  EXPECT_TRUE(Has(o, "error: " + out + "/checkpoint.ldck: write failed: File too large")) << o.output;
  EXPECT_EQ(Slurp(out + "/checkpoint.ldck"), before);
  EXPECT_EQ(Slurp(out + "/loops.csv"), loops_before);
  for (const auto& entry : fs::directory_iterator(out))
    EXPECT_EQ(entry.path().filename().string().find(".tmp."), std::string::npos) << entry.path();

  // With room again, the same resume completes from the kept checkpoint.
  o = RunCli("run --config " + config + " --out " + out + " --checkpoint-every 20 --resume");
  EXPECT_EQ(o.exit_code, 0) << o.output;
  EXPECT_EQ(CountLines(Slurp(out + "/loops.csv")), 61u);
}

// --- determinism ---------------------------------------------------------------------------

TEST(CliDeterminism, LoopsCsvIsByteIdenticalAcrossRunsPipeliningAndThreadCounts) {
  test::TempDir dir;
  const Outcome a = RunCli(DemoRun(dir.file("a"), "--set run.threads=2"));
  // a: the defaults (2 extraction threads up to run.pipeline_frames ahead); b: one extraction
  // thread at most one frame ahead; d: three extraction threads finishing frames out of order.
  const Outcome b = RunCli(DemoRun(dir.file("b"), "--set run.threads=2 --set run.pipeline_frames=1 --set run.extraction_threads=1"));
  const Outcome d = RunCli(DemoRun(dir.file("d"), "--set run.extraction_threads=3 --set run.pipeline_frames=5"));
  ASSERT_EQ(d.exit_code, 0) << d.output;
  const Outcome c = RunCli(DemoRun(dir.file("c"), "--set run.pipelined=false --set run.threads=1"));
  ASSERT_EQ(a.exit_code, 0) << a.output;
  ASSERT_EQ(b.exit_code, 0) << b.output;
  ASSERT_EQ(c.exit_code, 0) << c.output;
  const std::string loops = Slurp(dir.file("a/loops.csv"));
  EXPECT_EQ(CountLines(loops), 414u);
  EXPECT_NE(loops.find(",loop,"), std::string::npos);  // there is something to agree on
  EXPECT_EQ(Slurp(dir.file("b/loops.csv")), loops);
  EXPECT_EQ(Slurp(dir.file("c/loops.csv")), loops);
  EXPECT_EQ(Slurp(dir.file("d/loops.csv")), loops);
  // config/sample.yaml names the shipped vocabulary: none is trained or written (training's own
  // independence of the thread count is VocabularyTraining.ResultDoesNotDependOnTheThreadCount).
  EXPECT_FALSE(fs::exists(dir.file("a/vocabulary.ldv")));
  EXPECT_EQ(Slurp(dir.file("c/metrics.json")), Slurp(dir.file("a/metrics.json")));
  // The timing lives in frame_times.csv, not in loops.csv.
  EXPECT_EQ(loops.substr(0, loops.find('\n')).find("_ms"), std::string::npos);
  EXPECT_EQ(Slurp(dir.file("a/frame_times.csv")).rfind("frame,features_ms,transform_ms,query_ms,islands_ms,verification_ms,total_ms\n", 0), 0u);
}

// --- images --------------------------------------------------------------------------------

// Every file under `folder`, by relative path, with its content.
std::map<std::string, std::string> Snapshot(const std::string& folder) {
  std::map<std::string, std::string> files;
  if (!fs::exists(folder)) return files;
  for (const auto& entry : fs::recursive_directory_iterator(folder))
    if (entry.is_regular_file()) files[fs::relative(entry.path(), folder).string()] = Slurp(entry.path().string());
  return files;
}

// A finished run of `config` into OUT (another alpha than the default: a config.yaml written by
// a later run would differ). Returns what it left there.
std::map<std::string, std::string> EarlierRun(const std::string& config, const std::string& out) {
  const Outcome o = RunCli("run --config " + config + " --set detector.alpha=0.35 --out " + out);
  EXPECT_EQ(o.exit_code, 0) << o.output;
  const auto files = Snapshot(out);
  for (const char* name : {"loops.csv", "config.yaml", "vocabulary.ldv", "report.md"}) EXPECT_EQ(files.count(name), 1u) << name;
  return files;
}

// Image 7 of a 16-frame KITTI copy damaged after a finished run into OUT: the next run fails with
// exit 1 and "error: <image>: <problem> (dataset frame 7)" before any work, OUT as it was. With
// skip_unreadable_frames the frame is skipped with the same message as a warning.
void ExpectBadImageIsRefusedAndSkippable(const std::function<void(const std::string&)>& damage, const std::string& problem) {
  test::TempDir dir;
  const std::string root = MakeKitti(dir, 16);
  const std::string config = SmallConfig(dir, root);
  const std::string out = dir.file("out");
  const auto before = EarlierRun(config, out);
  damage(ImagePath(root, 7));
  const std::string message = ImagePath(root, 7) + ": " + problem + " (dataset frame 7)";
  const Outcome o = RunCli("run --config " + config + " --out " + out);
  EXPECT_EQ(o.exit_code, 1) << o.output;
  EXPECT_TRUE(Has(o, "error: " + message + "\n")) << o.output;
  EXPECT_FALSE(Has(o, "dataset: ")) << "found only after opening the dataset: " << o.output;
  EXPECT_TRUE(Snapshot(out) == before) << "the failed run changed " << out;
  const Outcome skipped = RunCli("run --config " + config + " --set dataset.skip_unreadable_frames=true --out " + dir.file("skip"));
  EXPECT_EQ(skipped.exit_code, 0) << skipped.output;
  EXPECT_TRUE(Has(skipped, "warning: " + message + "; frame skipped\n")) << skipped.output;
  const std::string loops = Slurp(dir.file("skip/loops.csv"));
  EXPECT_EQ(CountLines(loops), 16u);  // header + 15 frames
  EXPECT_EQ(loops.find("\n7,"), std::string::npos);  // rows name dataset frames: 7 is absent
  EXPECT_NE(loops.find("\n8,"), std::string::npos);
}

// A PNG whose compressed data is damaged passes the check when the dataset opens (header and end
// are intact) and fails only when frame 7 is decoded, after the vocabulary was trained on the even
// frames: OUT still holds the earlier run, its vocabulary.ldv included.
TEST(CliBadImages, AnImageThatFailsDuringDetectionLeavesTheEarlierRunIntact) {
  test::TempDir dir;
  const std::string root = MakeKitti(dir, 16);
  const std::string config = SmallConfig(dir, root);
  const std::string out = dir.file("out");
  const auto before = EarlierRun(config, out);
  std::string png = Slurp(ImagePath(root, 7));
  for (std::size_t i = png.size() / 3; i < png.size() / 2; ++i) png[i] = static_cast<char>(png[i] ^ 0x5a);
  test::WriteText(ImagePath(root, 7), png);
  const Outcome o = RunCli("run --config " + config + " --set vocabulary.train_step=2 --out " + out);
  EXPECT_EQ(o.exit_code, 1) << o.output;
  EXPECT_TRUE(Has(o, "error: " + ImagePath(root, 7) + ": ")) << o.output;
  EXPECT_TRUE(Has(o, "vocabulary: ")) << "failed before training the vocabulary: " << o.output;
  EXPECT_TRUE(Snapshot(out) == before) << "the failed run changed " << out;
  // Frame 9 damaged as well, three extraction threads: whichever finishes first, the error is
  // frame 7's, the first in the detector's order.
  test::WriteText(ImagePath(root, 9), png);
  const Outcome threads =
      RunCli("run --config " + config + " --set vocabulary.train_step=2 --set run.extraction_threads=3 --out " + out);
  EXPECT_EQ(threads.exit_code, 1) << threads.output;
  EXPECT_TRUE(Has(threads, "error: " + ImagePath(root, 7) + ": ")) << threads.output;
  EXPECT_FALSE(Has(threads, ImagePath(root, 9))) << threads.output;
  EXPECT_TRUE(Snapshot(out) == before) << "the failed run changed " << out;
}

TEST(CliBadImages, AMissingImageIsRefusedBeforeAnyWorkNamingIt) {
  ExpectBadImageIsRefusedAndSkippable([](const std::string& p) { fs::remove(p); }, "missing image");
}

TEST(CliBadImages, AnEmptyImageIsRefusedBeforeAnyWorkNamingIt) {
  ExpectBadImageIsRefusedAndSkippable([](const std::string& p) { test::WriteText(p, ""); }, "empty image file");
}

TEST(CliBadImages, ACorruptImageIsRefusedBeforeAnyWorkNamingIt) {
  ExpectBadImageIsRefusedAndSkippable([](const std::string& p) { test::WriteText(p, "GIF89a but not really an image"); },
                                      "not a decodable image (unknown or corrupt header)");
}

TEST(CliBadImages, ATruncatedPngIsRefusedBeforeAnyWorkNamingIt) {
  ExpectBadImageIsRefusedAndSkippable(
      [](const std::string& p) { const std::string png = Slurp(p); test::WriteText(p, png.substr(0, png.size() / 3)); },
      "truncated PNG (no IEND chunk at its end)");
}

// OpenCV decodes a truncated JPEG without an error, the missing rows grey: a silently wrong frame
// unless the file is checked for its end-of-image marker.
TEST(CliBadImages, ATruncatedJpegIsRefusedBeforeAnyWorkNamingIt) {
  test::TempDir dir;
  const std::string root = dir.file("jpeg");
  fs::create_directories(root);
  for (int k = 0; k < 12; ++k) {
    char name[32];
    std::snprintf(name, sizeof(name), "/%06d.jpg", k);
    cv::imwrite(root + name, cv::imread(kDemo + "/sequences/00/image_0/" + std::string(name).substr(1, 6) + ".png", cv::IMREAD_GRAYSCALE));
  }
  const std::string config = dir.file("folder.yaml");
  test::WriteText(config, "dataset:\n  type: folder\n  root: " + root + "\nvocabulary:\n  k: 4\n  levels: 3\n  train_step: 1\n");
  const std::string jpeg = Slurp(root + "/000005.jpg");
  test::WriteText(root + "/000005.jpg", jpeg.substr(0, jpeg.size() / 2));
  const Outcome o = RunCli("run --config " + config + " --out " + dir.file("out"));
  EXPECT_EQ(o.exit_code, 1) << o.output;
  EXPECT_TRUE(Has(o, "error: " + root + "/000005.jpg: truncated JPEG (no end-of-image marker at its end) (dataset frame 5)\n")) << o.output;
  EXPECT_FALSE(Has(o, "Premature end of JPEG file")) << o.output;  // OpenCV never saw it
  EXPECT_TRUE(Snapshot(dir.file("out")).empty());
}

// 16-bit and colour images of the same scenes give the loops.csv of the 8-bit grey ones (the
// 16-bit values are 257 times the 8-bit ones; colour is the grey in every channel).
void ExpectSameLoopsAsGrey(const std::function<void(int, cv::Mat*)>& convert) {
  test::TempDir grey_dir, dir;
  const Outcome grey = RunCli("run --config " + SmallConfig(grey_dir, MakeKitti(grey_dir, 16)) + " --out " + grey_dir.file("out"));
  ASSERT_EQ(grey.exit_code, 0) << grey.output;
  const Outcome o = RunCli("run --config " + SmallConfig(dir, MakeKitti(dir, 16, convert)) + " --out " + dir.file("out"));
  ASSERT_EQ(o.exit_code, 0) << o.output;
  const std::string loops = Slurp(dir.file("out/loops.csv"));
  EXPECT_EQ(CountLines(loops), 17u);
  EXPECT_EQ(loops, Slurp(grey_dir.file("out/loops.csv")));
  EXPECT_EQ(Slurp(dir.file("out/vocabulary.ldv")), Slurp(grey_dir.file("out/vocabulary.ldv")));
}

TEST(CliBadImages, SixteenBitImagesGiveTheLoopsOfTheEightBitOnes) {
  ExpectSameLoopsAsGrey([](int, cv::Mat* m) {
    m->convertTo(*m, CV_16U, 257.0);
    ASSERT_EQ(m->type(), CV_16UC1);
  });
}

TEST(CliBadImages, ColourImagesGiveTheLoopsOfTheGreyOnes) {
  ExpectSameLoopsAsGrey([](int k, cv::Mat* m) {
    cv::cvtColor(*m, *m, k % 2 ? cv::COLOR_GRAY2BGR : cv::COLOR_GRAY2BGRA);
  });
}

std::vector<std::vector<std::string>> CsvRows(const std::string& text) {
  std::vector<std::vector<std::string>> rows;
  std::istringstream in(text);
  for (std::string line; std::getline(in, line);) {
    rows.emplace_back();
    std::istringstream split(line);
    for (std::string f; std::getline(split, f, ',');) rows.back().push_back(f);
  }
  return rows;
}

// Sizes change along the sequence: every frame is processed at its own size (keypoints in its
// own pixels); verification compares keypoints, never sizes.
TEST(CliBadImages, ImagesChangingSizeAlongTheSequenceAreEachProcessed) {
  test::TempDir dir;
  const std::string root = MakeKitti(dir, 16, [](int k, cv::Mat* m) {
    if (k % 3 == 1) cv::resize(*m, *m, cv::Size(), 0.75, 0.75);
    else if (k % 3 == 2) cv::resize(*m, *m, cv::Size(), 1.5, 1.2);
  });
  const Outcome o = RunCli("run --config " + SmallConfig(dir, root) + " --out " + dir.file("out"));
  ASSERT_EQ(o.exit_code, 0) << o.output;
  const auto rows = CsvRows(Slurp(dir.file("out/loops.csv")));
  ASSERT_EQ(rows.size(), 17u);
  ASSERT_EQ(rows[0][13], "features");
  for (std::size_t k = 1; k < rows.size(); ++k) {
    EXPECT_GT(std::stoi(rows[k][13]), 100) << k;
    EXPECT_NE(rows[k][2], "no_features") << k;
  }
}

// A blank image has no corner: processed as a frame without features, status no_features.
TEST(CliBadImages, BlankImagesAreFramesWithoutFeaturesWithStatusNoFeatures) {
  test::TempDir dir;
  const std::string root = MakeKitti(dir, 16, [](int k, cv::Mat* m) { if (k % 4 == 2) m->setTo(cv::Scalar(128)); });
  const Outcome o = RunCli("run --config " + SmallConfig(dir, root) + " --out " + dir.file("out"));
  ASSERT_EQ(o.exit_code, 0) << o.output;
  const auto rows = CsvRows(Slurp(dir.file("out/loops.csv")));
  ASSERT_EQ(rows.size(), 17u);
  ASSERT_EQ(rows[0][2], "status");
  for (std::size_t k = 1; k < rows.size(); ++k) {
    const bool blank = (k - 1) % 4 == 2;
    EXPECT_EQ(rows[k][2] == "no_features", blank) << k << ": " << rows[k][2];
    EXPECT_EQ(rows[k][13] == "0", blank) << k << ": " << rows[k][13];
    EXPECT_EQ(rows[k][3], "-1") << k;  // never a loop
  }
}

TEST(CliBadImages, ASequenceWithoutAnyFeatureCannotTrainAVocabulary) {
  test::TempDir dir;
  const std::string root = MakeKitti(dir, 6, [](int, cv::Mat* m) { m->setTo(cv::Scalar(0)); });
  const Outcome o = RunCli("run --config " + SmallConfig(dir, root) + " --out " + dir.file("out"));
  EXPECT_EQ(o.exit_code, 1) << o.output;
  EXPECT_TRUE(Has(o, "error: cannot train a vocabulary on " + root + ": its frames have no features (blank images?)")) << o.output;
  EXPECT_FALSE(fs::exists(dir.file("out/config.yaml")));
}

// `vocab train --images`: a bad image fails the training with exit 1 and the file's name; the
// vocabulary that --out names stays as it was.
TEST(CliVocabTrain, BadImagesNameTheFileAndLeaveTheExistingVocabulary) {
  test::TempDir dir;
  const std::string images = dir.file("images");
  fs::create_directories(images);
  for (int k = 0; k < 4; ++k)
    fs::copy_file(kDemo + "/sequences/00/image_0/00000" + std::to_string(k) + ".png", images + "/" + std::to_string(k) + ".png");
  const std::string out = dir.file("v.ldv");
  const std::string train = "vocab train --images " + images + " --k 4 --levels 2 --threads 1 --out " + out;
  ASSERT_EQ(RunCli(train).exit_code, 0);
  const std::string vocabulary = Slurp(out);
  const std::string png = Slurp(images + "/1.png");
  const std::vector<std::pair<std::function<void()>, std::string>> cases = {
      {[&] { test::WriteText(images + "/1.png", ""); }, "1.png: empty image file"},
      {[&] { test::WriteText(images + "/1.png", "not an image"); }, "1.png: not a decodable image (unknown or corrupt header)"},
      {[&] { test::WriteText(images + "/1.png", png.substr(0, png.size() / 2)); }, "1.png: truncated PNG (no IEND chunk at its end)"},
      {[&] { cv::imwrite(images + "/1.tiff", cv::Mat(64, 64, CV_32FC1, cv::Scalar(0.5))); test::WriteText(images + "/1.png", png); },
       "1.tiff: unsupported image type (OpenCV type 5): expected 8-bit or 16-bit grey, BGR or BGRA"},
  };
  for (const auto& [damage, message] : cases) {
    damage();
    const Outcome o = RunCli(train);
    EXPECT_EQ(o.exit_code, 1) << message << "\n" << o.output;
    EXPECT_TRUE(Has(o, "error: " + images + "/" + message + "\n")) << o.output;
    EXPECT_EQ(Slurp(out), vocabulary) << message;
  }
  // Only blank images: nothing to train on (bad data, exit 1), named as such.
  fs::remove(images + "/1.tiff");
  for (int k = 0; k < 4; ++k) cv::imwrite(images + "/" + std::to_string(k) + ".png", cv::Mat(100, 120, CV_8UC1, cv::Scalar(90)));
  const Outcome o = RunCli(train);
  EXPECT_EQ(o.exit_code, 1) << o.output;
  EXPECT_TRUE(Has(o, "error: cannot train a vocabulary on " + images + ": its images have no features (blank images?)\n")) << o.output;
  EXPECT_EQ(Slurp(out), vocabulary);
}

// A full disk while the vocabulary is saved (EFBIG through a file-size limit, as in
// AFailedCheckpointSaveLeavesThePreviousCheckpointIntact): exit 1, the old file byte for byte.
TEST(CliVocabTrain, AFailedSaveLeavesTheExistingVocabularyIntact) {
  test::TempDir dir;
  const std::string out = dir.file("v.ldv");
  const std::string images = kDemo + "/sequences/00/image_0";
  ASSERT_EQ(RunCli("vocab train --images " + images + " --step 100 --k 3 --levels 2 --out " + out).exit_code, 0);
  const std::string small = Slurp(out);
  ASSERT_LT(small.size(), 512u * 8);
  const Outcome o = RunCli("vocab train --images " + images + " --step 40 --k 6 --levels 3 --out " + out, "trap '' XFSZ; ulimit -f 8;");
  EXPECT_EQ(o.exit_code, 1) << o.output;
  EXPECT_TRUE(Has(o, "error: " + out + ": write failed: File too large\n")) << o.output;
  EXPECT_EQ(Slurp(out), small);
  for (const auto& entry : fs::directory_iterator(dir.path())) EXPECT_EQ(entry.path().filename().string(), "v.ldv");
}

// --- poses, times, configs, vocabularies -----------------------------------------------------

// A 16-frame KITTI copy after a finished run into OUT, one of its files then replaced by `bad`:
// the next run fails with exit 1 and "error: <file><what>" (ROOT in `what` = the copy's root),
// OUT as it was.
void ExpectBadFileIsRefused(const std::string& relative, const std::function<std::string(const std::string&)>& bad,
                            std::string what) {
  test::TempDir dir;
  const std::string root = MakeKitti(dir, 16);
  for (std::size_t at; (at = what.find("ROOT")) != std::string::npos;) what.replace(at, 4, root);
  const std::string config = SmallConfig(dir, root);
  const std::string out = dir.file("out");
  const auto before = EarlierRun(config, out);
  const std::string path = root + "/" + relative;
  test::WriteText(path, bad(Slurp(path)));
  const Outcome o = RunCli("run --config " + config + " --out " + out);
  EXPECT_EQ(o.exit_code, 1) << o.output;
  EXPECT_TRUE(Has(o, "error: " + path + what + "\n")) << o.output;
  EXPECT_TRUE(Snapshot(out) == before) << "the failed run changed " << out;
}

// Line `line` (1-based) of `text` with its whitespace-separated field `field` (0-based) replaced.
std::string ReplaceField(const std::string& text, int line, int field, const std::string& value) {
  std::istringstream in(text);
  std::string out, l;
  for (int k = 1; std::getline(in, l); ++k) {
    if (k == line) {
      std::istringstream fields(l);
      std::string f, rebuilt;
      for (int i = 0; fields >> f; ++i) rebuilt += (i ? " " : "") + (i == field ? value : f);
      l = rebuilt;
    }
    out += l + "\n";
  }
  return out;
}

TEST(CliBadData, APoseFileShorterThanTheSequenceSaysBothCounts) {
  ExpectBadFileIsRefused("poses/00.txt", [](const std::string&) { return Lines(kDemo + "/poses/00.txt", 10); },
                         ": 10 poses for 16 frames (listed by ROOT/sequences/00/times.txt); poses pair with frames by order, so every frame needs one");
}

TEST(CliBadData, ANanPositionNamesFileLineAndColumn) {
  ExpectBadFileIsRefused("poses/00.txt", [](const std::string& poses) { return ReplaceField(poses, 4, 3, "nan"); },
                         ":4: pose entry is nan (column 4); a finite number is required");
}

TEST(CliBadData, NonMonotonicTimesNameTheLines) {
  ExpectBadFileIsRefused("sequences/00/times.txt", [](const std::string& times) { return ReplaceField(times, 3, 0, "9.140497e+00"); },
                         ":4: time 3.421285 s is not after 9.140497 s on line 3; times must increase");
}

TEST(CliBadData, EveryConfigProblemIsListedAtOnce) {
  test::TempDir dir;
  const std::string out = dir.file("out");
  const auto before = EarlierRun(SmallConfig(dir, MakeKitti(dir, 8)), out);
  const std::string bad = dir.file("bad.yaml");
  test::WriteText(bad, "detector:\n  alpha: high\n  no_such_key: 1\n  k: -2\nverification:\n  ratio: 7\nfeatures:\n  num_features: [1, 2]\n");
  Outcome o = RunCli("run --config " + bad + " --out " + out);
  EXPECT_EQ(o.exit_code, 1) << o.output;
  EXPECT_TRUE(Has(o, "error: " + bad + ": 6 configuration errors\n"
                     "  line 8: features.num_features: expected a single value, not a list\n"
                     "  line 2: detector.alpha: expected a finite number, got 'high'\n"
                     "  line 3: detector.no_such_key: unknown key\n"
                     "  dataset: root is empty\n"
                     "  detector: k must be >= 0 (got -2)\n"
                     "  verification: ratio must be in (0, 1] (got 7.000000)\n")) << o.output;
  // Overrides on the command line are checked the same way and named as such.
  o = RunCli("run --config " + SmallConfig(dir, dir.file("kitti")) + " --set detector.alpha=high --set detector.bogus=1"
             " --set verification.min_inliers=-3 --out " + out);
  EXPECT_EQ(o.exit_code, 1) << o.output;
  EXPECT_TRUE(Has(o, "small.yaml: 3 configuration errors\n"
                     "  --set detector.alpha: expected a finite number, got 'high'\n"
                     "  --set detector.bogus: unknown key\n"
                     "  verification: min_inliers must be >= 8 (got -3)\n")) << o.output;
  EXPECT_TRUE(Snapshot(out) == before) << "a refused config changed " << out;
}

TEST(CliBadData, AVocabularyOfAnotherDescriptorTypeOrSizeIsAFormatError) {
  test::TempDir dir;
  const std::string root = MakeKitti(dir, 8);
  const std::string config = SmallConfig(dir, root);
  // ORBvoc text with 16 float values per node (a SURF-like vocabulary), DBoW2 with 64-byte strings.
  test::WriteText(dir.file("float.txt"), "2 1 0 0\n0 1 0.5 0.25 0.125 0.5 0.25 0.125 0.5 0.25 0.125 0.5 0.25 0.125 0.5 0.25 0.125 0.5 1\n");
  Outcome o = RunCli("run --config " + config + " --vocab " + dir.file("float.txt") + " --out " + dir.file("out"));
  EXPECT_EQ(o.exit_code, 1) << o.output;
  EXPECT_TRUE(Has(o, "error: " + dir.file("float.txt") + ":2: ORBvoc text: descriptor byte 0 '0.5' is not a non-negative integer in 0..255 "
                  "(the file must hold 256-bit binary descriptors such as ORB: 32 byte values per node)\n")) << o.output;
  std::string bytes64;
  for (int i = 0; i < 64; ++i) bytes64 += "7 ";
  test::WriteText(dir.file("d64.yml"), "%YAML:1.0\n---\nvocabulary:\n   k: 2\n   L: 1\n   scoringType: 0\n   weightingType: 0\n   nodes:\n"
                  "      - { nodeId:1, parentId:0, weight:1., descriptor:\"" + bytes64 + "\" }\n   words:\n      - { wordId:0, nodeId:1 }\n");
  o = RunCli("run --config " + config + " --vocab " + dir.file("d64.yml") + " --out " + dir.file("out"));
  EXPECT_EQ(o.exit_code, 1) << o.output;
  EXPECT_TRUE(Has(o, "error: " + dir.file("d64.yml") + ": DBoW2 vocabulary: vocabulary.nodes[0]: descriptor has more than 32 "
                     "byte values (only 256-bit binary descriptors such as ORB are supported)\n")) << o.output;
  // Our own format, with another descriptor type in its header (byte 12: type 2, byte 16: 61 bytes).
  ASSERT_EQ(RunCli("vocab train --images " + root + "/sequences/00/image_0 --k 4 --levels 2 --out " + dir.file("v.ldv")).exit_code, 0);
  std::string ldv = Slurp(dir.file("v.ldv"));
  ldv[12] = 2;
  ldv[16] = 61;
  test::WriteText(dir.file("v.ldv"), ldv);
  o = RunCli("run --config " + config + " --vocab " + dir.file("v.ldv") + " --out " + dir.file("out"));
  EXPECT_EQ(o.exit_code, 1) << o.output;
  EXPECT_TRUE(Has(o, "error: " + dir.file("v.ldv") + ": vocabulary of descriptor type 2 with 61-byte descriptors; expected 256-bit binary (32 bytes)\n"))
      << o.output;
  EXPECT_TRUE(Snapshot(dir.file("out")).empty()) << "a refused vocabulary left files";
}

TEST(CliBadData, ADirectIndexLevelTheVocabularyDoesNotHaveNamesTheKeyAndTheFile) {
  test::TempDir dir;
  const std::string root = MakeKitti(dir, 8);
  ASSERT_EQ(RunCli("vocab train --images " + root + "/sequences/00/image_0 --k 4 --levels 2 --out " + dir.file("v.ldv")).exit_code, 0);
  const Outcome o = RunCli("run --config " + SmallConfig(dir, root) + " --vocab " + dir.file("v.ldv") +
                           " --set detector.direct_index_levels_up=2 --out " + dir.file("out"));
  EXPECT_EQ(o.exit_code, 1) << o.output;
  EXPECT_TRUE(Has(o, "error: " + dir.file("v.ldv") + ": 1 configuration error\n"
                     "  detector.direct_index_levels_up: 2 levels up does not fit this vocabulary of 2 levels (must be 0..1)\n"))
      << o.output;
  EXPECT_TRUE(Snapshot(dir.file("out")).empty()) << "a refused run left files";
}

// Without a vocabulary file the levels are in the config: refused before any work; in a sweep
// every setting's level is checked against the vocabulary before any setting runs.
TEST(CliBadData, ADirectIndexLevelAboveTheTrainedVocabularyIsAConfigError) {
  test::TempDir dir;
  const std::string root = MakeKitti(dir, 8);
  const std::string config = SmallConfig(dir, root);
  Outcome o = RunCli("run --config " + config + " --set vocabulary.levels=2 --out " + dir.file("out"));
  EXPECT_EQ(o.exit_code, 1) << o.output;
  EXPECT_TRUE(Has(o, "  detector: direct_index_levels_up must be < vocabulary.levels (got 2 levels up of a 2-level vocabulary)\n"))
      << o.output;
  EXPECT_FALSE(Has(o, "dataset: ")) << "found only after opening the dataset: " << o.output;
  o = RunCli("sweep --config " + config + " --param detector.direct_index_levels_up=1,3 --out " + dir.file("sweep"));
  EXPECT_EQ(o.exit_code, 1) << o.output;
  EXPECT_TRUE(Has(o, "error: --param detector.direct_index_levels_up: 1 configuration error\n"
                     "  detector: direct_index_levels_up must be < vocabulary.levels (got 3 levels up of a 3-level vocabulary)\n"))
      << o.output;
  // A vocabulary file's levels are known once it is loaded: every setting is checked then.
  ASSERT_EQ(RunCli("vocab train --images " + root + "/sequences/00/image_0 --k 4 --levels 2 --out " + dir.file("v.ldv")).exit_code, 0);
  o = RunCli("sweep --config " + config + " --vocab " + dir.file("v.ldv") + " --param detector.direct_index_levels_up=1,2 --out " +
             dir.file("sweep"));
  EXPECT_EQ(o.exit_code, 1) << o.output;
  EXPECT_TRUE(Has(o, "error: " + dir.file("v.ldv") + ": 1 configuration error\n"
                     "  detector.direct_index_levels_up: 2 levels up does not fit this vocabulary of 2 levels (must be 0..1)\n"))
      << o.output;
  EXPECT_FALSE(fs::exists(dir.file("sweep/pr.csv")));
}

// --- output folder -------------------------------------------------------------------------

TEST(CliOutput, AnUnwritableOutputFolderFailsAtOnceWithTheReason) {
  test::TempDir dir;
  test::WriteText(dir.file("a_file"), "x");
  // Under a regular file (root can write anywhere else, so permissions would not do).
  Outcome o = RunCli(DemoRun(dir.file("a_file/sub")));
  EXPECT_EQ(o.exit_code, 1) << o.output;
  EXPECT_TRUE(Has(o, "error: " + dir.file("a_file/sub") + ": cannot create the output folder: Not a directory")) << o.output;
  EXPECT_FALSE(Has(o, "dataset:")) << "failed only after opening the dataset: " << o.output;
  o = RunCli(DemoRun("/proc/loopdetect_out"));
  EXPECT_EQ(o.exit_code, 1) << o.output;
  EXPECT_TRUE(Has(o, "error: /proc/loopdetect_out: cannot create the output folder: No such file or directory")) << o.output;
  o = RunCli(DemoRun(dir.file("a_file")));
  EXPECT_EQ(o.exit_code, 1) << o.output;
  EXPECT_TRUE(Has(o, "error: " + dir.file("a_file") + ": cannot create the output folder")) << o.output;
}

// A read-only file system (a real one: root ignores permission bits) refuses the probe file.
TEST(CliOutput, AReadOnlyFileSystemIsRefusedBeforeAnyWork) {
  test::TempDir dir;
  const std::string mnt = dir.file("ro");
  fs::create_directories(mnt);
  if (::mount("tmpfs", mnt.c_str(), "tmpfs", MS_RDONLY, "size=64k") != 0) GTEST_SKIP() << "cannot mount a tmpfs here";
  const Outcome o = RunCli(DemoRun(mnt));
  ::umount(mnt.c_str());
  EXPECT_EQ(o.exit_code, 1) << o.output;
  EXPECT_TRUE(Has(o, "error: " + mnt + ": cannot write into the output folder: Read-only file system")) << o.output;
}

}  // namespace
}  // namespace loopdetect
