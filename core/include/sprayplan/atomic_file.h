#pragma once
// Output files that appear whole or not at all. A file is written under a temporary name in its
// own folder (DIR/.NAME.PID.tmp: same file system, so the rename is atomic; hidden, and unique
// per process), flushed and fsync'ed, then renamed over NAME. A full disk, a killed process or a
// target that cannot be replaced leaves the old NAME as it was and no temporary behind (a
// temporary of a killed process may remain; its name says whose it was).
//
// A CommitGroup makes a set of files change together: while one is alive on this thread, a
// committed AtomicFile is only written and synced; the renames wait for the group's commit(),
// which makes them in commit order after checking that every target can be replaced. So
// write_outputs replaces guns.csv, samples.csv, coating.ply and then report.json only once all
// four were written, and a failure part-way leaves the previous run's set intact.

#include <cstdio>
#include <string>
#include <string_view>
#include <vector>

namespace sprayplan {

class AtomicFile {
 public:
  /// Opens the temporary for writing; Error(kEnvironment) naming `path` when it cannot.
  explicit AtomicFile(std::string path);
  ~AtomicFile();  // removes the temporary unless it was renamed or handed to a group
  AtomicFile(const AtomicFile&) = delete;
  AtomicFile& operator=(const AtomicFile&) = delete;

  /// For fprintf and fwrite; errors are collected by the stream and reported by commit().
  std::FILE* file() const { return file_; }
  void write(std::string_view bytes);
  /// Flushes, fsyncs and closes, then renames onto path() (or leaves that to the CommitGroup of
  /// this thread). Error(kEnvironment) naming path() when any step fails; the temporary is gone.
  void commit();

  const std::string& path() const { return path_; }
  const std::string& temp_path() const { return temp_; }

 private:
  std::string path_, temp_;
  std::FILE* file_ = nullptr;
  bool done_ = false;  // renamed, or owned by a group
};

class CommitGroup {
 public:
  CommitGroup();   // becomes this thread's current group (groups nest)
  ~CommitGroup();  // removes the temporaries of files it has not renamed
  CommitGroup(const CommitGroup&) = delete;
  CommitGroup& operator=(const CommitGroup&) = delete;

  /// Renames every file handed over, in that order, after checking that none of the targets is
  /// a directory; then syncs the folders. Error(kEnvironment) naming the file that failed.
  void commit();

  /// The innermost group alive on this thread, or null.
  static CommitGroup* current();

 private:
  friend class AtomicFile;
  struct Staged {
    std::string temp, path;
  };
  std::vector<Staged> staged_;
  CommitGroup* outer_;
};

/// The temporary name AtomicFile uses for `path` (for tests that look for leftovers).
std::string atomic_temp_path(const std::string& path);

}  // namespace sprayplan
