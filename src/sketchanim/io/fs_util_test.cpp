#include "sketchanim/io/fs_util.h"

#include <gtest/gtest.h>
#include <sys/resource.h>
#include <sys/stat.h>
#include <sys/wait.h>

#include <csignal>
#include <unistd.h>

#include "sketchanim/core/error.h"
#include "test_util.h"

using namespace sketchanim;
namespace fs = std::filesystem;

TEST(AtomicOutput, NothingUnderTheFinalNameUntilCommit) {
  auto dir = sketchanim::testing::freshTempDir();
  std::string final = (dir / "out.json").string();
  {
    AtomicOutput out(final);
    EXPECT_EQ(fs::path(out.tempPath()).parent_path(), dir);
    EXPECT_EQ(fs::path(out.tempPath()).extension(), ".json");
    sketchanim::testing::writeFile(out.tempPath(), "partial");
    EXPECT_FALSE(fs::exists(final));
    // destroyed without commit: the temporary goes away
  }
  EXPECT_TRUE(sketchanim::testing::listDir(dir).empty());
  {
    AtomicOutput out(final);
    sketchanim::testing::writeFile(out.tempPath(), "done");
    out.commit();
  }
  EXPECT_EQ(sketchanim::testing::readFile(final), "done");
  EXPECT_EQ(sketchanim::testing::listDir(dir), std::vector<std::string>{"out.json"});
}

TEST(AtomicOutput, ReplacesAnExistingOutputOnlyWhenComplete) {
  auto dir = sketchanim::testing::freshTempDir();
  std::string final = (dir / "out.txt").string();
  writeTextFileAtomic(final, "old");
  try {
    AtomicOutput out(final);
    sketchanim::testing::writeFile(out.tempPath(), "half");
    throw std::runtime_error("simulated failure mid-write");
  } catch (const std::runtime_error&) {
  }
  EXPECT_EQ(sketchanim::testing::readFile(final), "old");
  writeTextFileAtomic(final, "new");
  EXPECT_EQ(sketchanim::testing::readFile(final), "new");
}

TEST(CheckOutputPath, RefusesInputsAndMissingFolders) {
  auto dir = sketchanim::testing::freshTempDir();
  std::string in = (dir / "in.png").string();
  sketchanim::testing::writeFile(in, "x");
  EXPECT_THROW(checkOutputPath(in, {"other", in}), InputError);
  // the same file through another spelling
  EXPECT_THROW(checkOutputPath((dir / "." / "in.png").string(), {in}), InputError);
  EXPECT_THROW(checkOutputPath((dir / "nope" / "out.png").string(), {in}), InputError);
  EXPECT_NO_THROW(checkOutputPath((dir / "out.png").string(), {in}));
  // A folder output written with a trailing slash names that folder.
  EXPECT_NO_THROW(checkOutputPath((dir / "frames").string() + "/", {in}));
  EXPECT_THROW(checkOutputPath((dir / "nope" / "frames").string() + "//", {in}), InputError);
  try {
    checkOutputPath(in, {in});
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("would overwrite the input"), std::string::npos);
  }
}

TEST(WriteTextFileAtomic, ReadOnlyFolderGivesInputError) {
  if (::geteuid() == 0) GTEST_SKIP() << "root ignores folder permissions";
  auto dir = sketchanim::testing::freshTempDir();
  fs::permissions(dir, fs::perms::owner_read | fs::perms::owner_exec);
  EXPECT_THROW(writeTextFileAtomic((dir / "x.txt").string(), "x"), InputError);
  fs::permissions(dir, fs::perms::owner_all);
}

TEST(WriteTextFileAtomic, MissingFolderLeavesNothing) {
  auto dir = sketchanim::testing::freshTempDir();
  EXPECT_THROW(writeTextFileAtomic((dir / "missing" / "x.txt").string(), "x"), InputError);
  EXPECT_TRUE(sketchanim::testing::listDir(dir).empty());
}

TEST(WriteTextFileAtomic, FailedWriteLeavesNoPartialFile) {
  // A file-size limit makes the write fail part way (EFBIG), as a full disk would.
  auto dir = sketchanim::testing::freshTempDir();
  std::string final = (dir / "big.txt").string();
  pid_t pid = ::fork();
  if (pid == 0) {
    std::signal(SIGXFSZ, SIG_IGN);
    struct rlimit lim {4096, 4096};
    ::setrlimit(RLIMIT_FSIZE, &lim);
    int code = 3;
    try {
      writeTextFileAtomic(final, std::string(1 << 20, 'x'));
      code = 0;
    } catch (const InputError&) {
      code = 1;
    }
    ::_exit(code);
  }
  int status = 0;
  ::waitpid(pid, &status, 0);
  ASSERT_TRUE(WIFEXITED(status));
  EXPECT_EQ(WEXITSTATUS(status), 1) << "the write should have failed with an InputError";
  EXPECT_TRUE(sketchanim::testing::listDir(dir).empty()) << "no partial output may remain";
}

TEST(ReadTextFile, ClearErrors) {
  auto dir = sketchanim::testing::freshTempDir();
  try {
    readTextFile(dir.string());
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("is a directory"), std::string::npos);
  }
  sketchanim::testing::writeFile(dir / "big.txt", std::string(100, 'x'));
  EXPECT_THROW(readTextFile((dir / "big.txt").string(), 10), InputError);
  EXPECT_EQ(readTextFile((dir / "big.txt").string()).size(), 100u);
}

TEST(Crc32, CheckValueAndIncremental) {
  const std::string s = "123456789";
  EXPECT_EQ(sketchanim::crc32(s.data(), s.size()), 0xCBF43926u);  // the standard check value
  EXPECT_EQ(sketchanim::crc32(s.data() + 4, 5, sketchanim::crc32(s.data(), 4)), 0xCBF43926u);
  EXPECT_EQ(sketchanim::crc32(nullptr, 0), 0u);
}
