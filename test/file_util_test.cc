// Atomic writes under failure: a write that runs out of space (a full tmpfs, or a file-size
// limit) fails with IoError naming the file and the reason, leaves the previous file byte for
// byte as it was, and leaves no temporary file behind. Every file the library writes goes
// through WriteFileAtomically; the real writers are checked on a full disk too.
#include "loopdetect/core/file_util.h"

#include <signal.h>
#include <sys/mount.h>
#include <sys/resource.h>

#include <filesystem>
#include <string>

#include <gtest/gtest.h>

#include "loopdetect/database.h"
#include "loopdetect/errors.h"
#include "loopdetect/loop_detector.h"
#include "loopdetect/vocabulary/vocabulary_access.h"
#include "test/fixture_util.h"
#include "test/test_util.h"

namespace loopdetect {
namespace {

namespace fs = std::filesystem;
using test::ThrowsWith;

bool NoTemporaries(const std::string& folder) {
  for (const auto& entry : fs::directory_iterator(folder))
    if (entry.path().filename().string().find(".tmp.") != std::string::npos) return false;
  return true;
}

// Lowers this process's file-size limit for its lifetime (SIGXFSZ ignored, so that writes past
// the limit fail with EFBIG, as they would with ENOSPC on a full disk).
class FileSizeLimit {
 public:
  explicit FileSizeLimit(rlim_t bytes) {
    getrlimit(RLIMIT_FSIZE, &saved_);
    old_handler_ = signal(SIGXFSZ, SIG_IGN);
    rlimit lowered = saved_;
    lowered.rlim_cur = bytes;
    setrlimit(RLIMIT_FSIZE, &lowered);
  }
  ~FileSizeLimit() {
    setrlimit(RLIMIT_FSIZE, &saved_);
    signal(SIGXFSZ, old_handler_);
  }

 private:
  rlimit saved_{};
  sighandler_t old_handler_ = SIG_DFL;
};

TEST(AtomicWrite, AWriteOverTheFileSizeLimitKeepsThePreviousFile) {
  test::TempDir dir;
  const std::string path = dir.file("results.csv");
  const std::string previous(5000, 'p');
  internal::WriteFileAtomically(path, previous);
  {
    FileSizeLimit limit(16384);
    EXPECT_TRUE(ThrowsWith<IoError>([&] { internal::WriteFileAtomically(path, std::string(100000, 'n')); },
                                    {path + ": write failed: File too large"}));
    EXPECT_TRUE(ThrowsWith<IoError>(
        [&] { internal::WriteFileAtomically(path, [](std::ostream& out) { out << std::string(20000, 's'); }); },
        {path + ": write failed: File too large"}));
  }
  EXPECT_EQ(test::ReadText(path), previous);
  EXPECT_TRUE(NoTemporaries(dir.path()));
  internal::WriteFileAtomically(path, "after");  // the limit gone, writes work again
  EXPECT_EQ(test::ReadText(path), "after");
}

// A real full disk: a 256 KiB tmpfs (needs root and mount rights; skipped elsewhere).
class FullDisk : public ::testing::Test {
 protected:
  void SetUp() override {
    mount_point_ = dir_.file("disk");
    fs::create_directories(mount_point_);
    if (::mount("tmpfs", mount_point_.c_str(), "tmpfs", 0, "size=256k") != 0) GTEST_SKIP() << "cannot mount a tmpfs here";
    mounted_ = true;
  }
  void TearDown() override {
    if (mounted_) ::umount(mount_point_.c_str());
  }
  std::string File(const std::string& name) const { return mount_point_ + "/" + name; }
  test::TempDir dir_;
  std::string mount_point_;
  bool mounted_ = false;
};

TEST_F(FullDisk, AWriteThatRunsOutOfSpaceKeepsThePreviousFile) {
  const std::string path = File("checkpoint.ldck");
  const std::string previous(100 * 1024, 'p');
  internal::WriteFileAtomically(path, previous);
  // The new version fits the disk alone, not beside the previous one (which stays until the rename).
  EXPECT_TRUE(ThrowsWith<IoError>([&] { internal::WriteFileAtomically(path, std::string(200 * 1024, 'n')); },
                                  {path + ": write failed: No space left on device"}));
  EXPECT_EQ(test::ReadText(path), previous);
  EXPECT_TRUE(NoTemporaries(mount_point_));
}

TEST_F(FullDisk, TheLibrarysWritersFailCleanlyOnAFullDisk) {
  // Vocabulary, database and checkpoint files, each saved once, then again when it no longer fits.
  const auto vocabulary = std::make_shared<const Vocabulary>(internal::MakeSyntheticVocabulary(4, 4, 2));  // ~20 KB
  vocabulary->Save(File("voc.ldv"));
  const std::string voc_before = test::ReadText(File("voc.ldv"));
  Database db(vocabulary, 1);
  LoopDetectorOptions options;
  options.direct_index_levels_up = 1;
  LoopDetector detector(vocabulary, options);
  Features f;
  for (int i = 0; i < 300; ++i) {
    f.keypoints.push_back({static_cast<float>(i), static_cast<float>(i % 17), 31.f, 0.f, 1.f, 0});
    f.descriptors.push_back(vocabulary->node_descriptor(vocabulary->node_of_word(static_cast<WordId>(i % 200))));
  }
  db.Add(f.descriptors);
  detector.Process(f, 0.0);
  db.Save(File("db.lddb"));
  detector.Save(File("state.ldck"));
  const std::string db_before = test::ReadText(File("db.lddb")), state_before = test::ReadText(File("state.ldck"));
  test::WriteText(File("filler"), std::string(256 * 1024 - 40 * 1024 - voc_before.size() - db_before.size() - state_before.size(), 'f'));
  // About 40 KiB are left; the new versions need more than that.
  for (int i = 1; i < 40; ++i) db.Add(f.descriptors);
  for (int i = 1; i < 4; ++i) detector.Process(f, i);
  EXPECT_TRUE(ThrowsWith<IoError>([&] { vocabulary->Save(File("voc.yml")); }, {File("voc.yml"), "No space left on device"}));
  EXPECT_TRUE(ThrowsWith<IoError>([&] { db.Save(File("db.lddb")); }, {File("db.lddb") + ": write failed: No space left on device"}));
  EXPECT_TRUE(ThrowsWith<IoError>([&] { detector.Save(File("state.ldck")); },
                                  {File("state.ldck") + ": write failed: No space left on device"}));
  EXPECT_EQ(test::ReadText(File("voc.ldv")), voc_before);
  EXPECT_EQ(test::ReadText(File("db.lddb")), db_before);
  EXPECT_EQ(test::ReadText(File("state.ldck")), state_before);
  EXPECT_FALSE(fs::exists(File("voc.yml")));
  EXPECT_TRUE(NoTemporaries(mount_point_));
  EXPECT_EQ(LoopDetector::Load(File("state.ldck"), vocabulary, options).num_frames(), 1u);  // still loads
}

}  // namespace
}  // namespace loopdetect
