#include "sprayplan/atomic_file.h"

#include <fcntl.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <filesystem>
#include <set>

#include "sprayplan/error.h"

namespace sprayplan {

namespace {

thread_local CommitGroup* g_current = nullptr;

Error write_error(const std::string& path, int err) {
  return environment_error("cannot write '" + path +
                           "': " + (err ? std::string(std::strerror(err)) : std::string("write failed")) +
                           (err == ENOSPC || err == EDQUOT ? " (the disk is full)" : ""));
}

void remove_quietly(const std::string& path) {
  std::error_code ignored;
  std::filesystem::remove(path, ignored);
}

void sync_folder(const std::string& folder) {
  // Makes the renames themselves durable; a folder that cannot be opened or synced (some network
  // file systems) costs only that durability, not correctness.
  const int fd = ::open(folder.empty() ? "." : folder.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
  if (fd < 0) return;
  ::fsync(fd);
  ::close(fd);
}

}  // namespace

std::string atomic_temp_path(const std::string& path) {
  const std::filesystem::path p(path);
  // Appended piece by piece: g++ 12 warns falsely (-Wrestrict) on "." + std::string.
  std::string name(1, '.');
  name.append(p.filename().string()).append(".").append(std::to_string(::getpid())).append(".tmp");
  return (p.parent_path() / name).string();
}

AtomicFile::AtomicFile(std::string path) : path_(std::move(path)), temp_(atomic_temp_path(path_)) {
  std::error_code ec;
  if (std::filesystem::is_directory(path_, ec))
    throw environment_error("cannot write '" + path_ + "': it is a directory");
  file_ = std::fopen(temp_.c_str(), "wb");
  if (!file_) throw write_error(path_, errno);
}

AtomicFile::~AtomicFile() {
  if (file_) std::fclose(file_);
  if (!done_) remove_quietly(temp_);
}

void AtomicFile::write(std::string_view bytes) {
  if (file_ && !bytes.empty()) std::fwrite(bytes.data(), 1, bytes.size(), file_);
}

void AtomicFile::commit() {
  if (!file_) throw environment_error("cannot write '" + path_ + "': committed twice");
  // The first error wins: the flush, sync and close after a failed write may report something
  // less telling. The stream keeps only a flag, not the reason; errno, set by its last failed
  // write (the writes after a first failure fail the same way), is the best account left.
  int err = 0;
  if (std::ferror(file_)) err = errno ? errno : EIO;
  if (!err && std::fflush(file_) != 0) err = errno ? errno : EIO;
  if (!err && ::fsync(::fileno(file_)) != 0 && errno != EINVAL && errno != EROFS) err = errno;
  if (std::fclose(file_) != 0 && !err) err = errno ? errno : EIO;
  file_ = nullptr;
  if (err) {
    remove_quietly(temp_);
    done_ = true;
    throw write_error(path_, err);
  }
  if (CommitGroup* g = CommitGroup::current()) {
    g->staged_.push_back({temp_, path_});
    done_ = true;
    return;
  }
  if (std::rename(temp_.c_str(), path_.c_str()) != 0) {
    const int e = errno;
    remove_quietly(temp_);
    done_ = true;
    throw write_error(path_, e);
  }
  done_ = true;
  sync_folder(std::filesystem::path(path_).parent_path().string());
}

CommitGroup::CommitGroup() : outer_(g_current) { g_current = this; }

CommitGroup::~CommitGroup() {
  for (const Staged& s : staged_) remove_quietly(s.temp);
  g_current = outer_;
}

CommitGroup* CommitGroup::current() { return g_current; }

void CommitGroup::commit() {
  // A target that rename() cannot replace is found before anything is replaced.
  for (const Staged& s : staged_) {
    std::error_code ec;
    if (std::filesystem::is_directory(s.path, ec))
      throw environment_error("cannot write '" + s.path + "': it is a directory");
  }
  std::set<std::string> folders;
  while (!staged_.empty()) {
    const Staged s = staged_.front();
    if (std::rename(s.temp.c_str(), s.path.c_str()) != 0) throw write_error(s.path, errno);
    staged_.erase(staged_.begin());
    folders.insert(std::filesystem::path(s.path).parent_path().string());
  }
  for (const std::string& f : folders) sync_folder(f);
}

}  // namespace sprayplan
