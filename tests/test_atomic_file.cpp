// Files that appear whole or not at all (atomic_file.h): the temporary and the rename, a failed
// write leaving the old file and no temporary, and a CommitGroup replacing a set together.
#include <gtest/gtest.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <csignal>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

#include "sprayplan/atomic_file.h"
#include "sprayplan/error.h"
#include "test_files.h"

namespace sprayplan {
namespace {

namespace fs = std::filesystem;
using test::read_all;

fs::path fresh_dir(const std::string& name) {
  fs::path dir = fs::path(SPRAYPLAN_TEST_TMP_DIR) / "atomic_file" / name;
  fs::remove_all(dir);
  fs::create_directories(dir);
  return dir;
}

void put(const fs::path& p, const std::string& text) { std::ofstream(p, std::ios::binary) << text; }

/// Names in `dir` that are temporaries (".NAME.PID.tmp").
int temporaries(const fs::path& dir) {
  int n = 0;
  for (const auto& e : fs::directory_iterator(dir)) {
    const std::string name = e.path().filename().string();
    n += name.size() > 4 && name.front() == '.' && name.substr(name.size() - 4) == ".tmp";
  }
  return n;
}

TEST(AtomicFile, TheTargetAppearsOnlyOnCommit) {
  const fs::path dir = fresh_dir("commit");
  const fs::path target = dir / "out.txt";
  put(target, "old");
  {
    AtomicFile f(target.string());
    EXPECT_EQ(fs::path(f.temp_path()).parent_path(), dir);  // same folder: rename is atomic
    f.write("new contents");
    EXPECT_EQ(read_all(target), "old");
    EXPECT_EQ(temporaries(dir), 1);
    f.commit();
  }
  EXPECT_EQ(read_all(target), "new contents");
  EXPECT_EQ(temporaries(dir), 0);
  {
    AtomicFile abandoned(target.string());
    abandoned.write("never committed");
  }  // an exception between open and commit: the temporary goes, the target stays
  EXPECT_EQ(read_all(target), "new contents");
  EXPECT_EQ(temporaries(dir), 0);
}

TEST(AtomicFile, ATargetThatIsAFolderOrAMissingFolderFailsCleanly) {
  const fs::path dir = fresh_dir("folder");
  fs::create_directories(dir / "taken");
  try {
    AtomicFile f((dir / "taken").string());
    ADD_FAILURE() << "opened a folder";
  } catch (const Error& e) {
    EXPECT_EQ(e.kind(), ErrorKind::kEnvironment);
    EXPECT_NE(std::string(e.what()).find("it is a directory"), std::string::npos) << e.what();
  }
  try {
    AtomicFile f((dir / "missing" / "out.txt").string());
    ADD_FAILURE() << "opened a file in a missing folder";
  } catch (const Error& e) {
    EXPECT_EQ(e.kind(), ErrorKind::kEnvironment);
    EXPECT_NE(std::string(e.what()).find("No such file or directory"), std::string::npos) << e.what();
  }
  EXPECT_EQ(temporaries(dir), 0);
}

// A full disk, simulated: the file-size limit makes write() fail with EFBIG part-way, as ENOSPC
// would (SIGXFSZ ignored, so the call fails instead of killing the process). In a child, so the
// limit does not bind the test runner.
TEST(AtomicFile, AFailedWriteKeepsTheOldFileAndLeavesNoTemporary) {
  const fs::path dir = fresh_dir("full");
  const fs::path target = dir / "big.csv";
  put(target, "the previous run's file\n");
  const pid_t pid = fork();
  ASSERT_GE(pid, 0);
  if (pid == 0) {
    std::signal(SIGXFSZ, SIG_IGN);
    const rlimit fsize{64 * 1024, 64 * 1024};
    setrlimit(RLIMIT_FSIZE, &fsize);
    int code = 1;
    try {
      AtomicFile f(target.string());
      const std::string line(1000, 'x');
      for (int i = 0; i < 1000; ++i) std::fprintf(f.file(), "%s\n", line.c_str());  // 1 MB
      f.commit();
    } catch (const Error& e) {
      const std::string m = e.what();
      code = e.kind() == ErrorKind::kEnvironment &&
                     m.find("cannot write '" + target.string() + "'") != std::string::npos &&
                     m.find("File too large") != std::string::npos
                 ? 0
                 : 2;
    }
    _exit(code);
  }
  int status = 0;
  ASSERT_EQ(waitpid(pid, &status, 0), pid);
  ASSERT_TRUE(WIFEXITED(status)) << "signal " << WTERMSIG(status);
  EXPECT_EQ(WEXITSTATUS(status), 0);
  EXPECT_EQ(read_all(target), "the previous run's file\n");
  EXPECT_EQ(temporaries(dir), 0);
}

TEST(AtomicFile, AGroupReplacesItsFilesTogetherOrNotAtAll) {
  const fs::path dir = fresh_dir("group");
  put(dir / "a.txt", "old a");
  put(dir / "b.txt", "old b");
  {
    CommitGroup g;
    AtomicFile a((dir / "a.txt").string());
    a.write("new a");
    a.commit();
    EXPECT_EQ(read_all(dir / "a.txt"), "old a");  // waits for the group
    AtomicFile b((dir / "b.txt").string());
    b.write("new b");
    b.commit();
    g.commit();
  }
  EXPECT_EQ(read_all(dir / "a.txt"), "new a");
  EXPECT_EQ(read_all(dir / "b.txt"), "new b");
  EXPECT_EQ(temporaries(dir), 0);
  // The second file fails (its target became a folder): the first is not replaced either.
  fs::remove(dir / "b.txt");
  fs::create_directories(dir / "b.txt");
  try {
    CommitGroup g;
    AtomicFile a((dir / "a.txt").string());
    a.write("newer a");
    a.commit();
    AtomicFile b((dir / "b.txt").string());
    ADD_FAILURE() << "opened a folder";
  } catch (const Error& e) {
    EXPECT_EQ(e.kind(), ErrorKind::kEnvironment);
  }
  EXPECT_EQ(read_all(dir / "a.txt"), "new a");
  EXPECT_EQ(temporaries(dir), 0);
  // A target that turns into a folder after it was written is found before any rename.
  fs::remove(dir / "b.txt");
  try {
    CommitGroup g;
    AtomicFile a((dir / "a.txt").string());
    a.write("newest a");
    a.commit();
    AtomicFile b((dir / "b.txt").string());
    b.write("b");
    b.commit();
    fs::create_directories(dir / "b.txt");
    g.commit();
    ADD_FAILURE() << "renamed onto a folder";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("b.txt': it is a directory"), std::string::npos) << e.what();
  }
  EXPECT_EQ(read_all(dir / "a.txt"), "new a");
  EXPECT_EQ(temporaries(dir), 0);
  EXPECT_EQ(CommitGroup::current(), nullptr);
}

}  // namespace
}  // namespace sprayplan
