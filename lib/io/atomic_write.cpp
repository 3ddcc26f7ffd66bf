#include "io/atomic_write.hpp"

#include <fcntl.h>
#include <sys/file.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>

#include "io/errors.hpp"
#include "io/interrupt.hpp"

namespace ffr::io {

namespace {

// Temporary files of `target` that a killed ffr left (".NAME.tmp.XXXXXX" in its folder). A
// writer holds an flock on its temporary file from creation to rename, so one that can be
// locked has no live owner and is removed.
void remove_stray_temporaries(const std::filesystem::path& dir, const std::string& name) {
  namespace fs = std::filesystem;
  const std::string prefix = "." + name + ".tmp.";
  std::error_code ec;
  for (const auto& e : fs::directory_iterator(dir, ec)) {
    const std::string n = e.path().filename().string();
    if (n.size() != prefix.size() + 6 || n.compare(0, prefix.size(), prefix) != 0) continue;
    const int fd = ::open(e.path().c_str(), O_RDONLY | O_NOFOLLOW | O_CLOEXEC);
    if (fd < 0) continue;
    if (::flock(fd, LOCK_EX | LOCK_NB) == 0) ::unlink(e.path().c_str());
    ::close(fd);
  }
}

// Refuses a target that is not a regular file (or a new path): a device, a FIFO, a socket, a
// folder or a symbolic link would otherwise be replaced by the rename.
void check_target(const std::string& path) {
  if (path.empty()) throw InputError("got an empty output path; expected the name of a file");
  struct stat st;
  if (::lstat(path.c_str(), &st) != 0) return;
  if (S_ISREG(st.st_mode)) return;
  throw InputError(path + ": is " +
                   (S_ISDIR(st.st_mode)    ? std::string("a folder")
                    : S_ISLNK(st.st_mode)  ? std::string("a symbolic link")
                    : S_ISFIFO(st.st_mode) ? std::string("a FIFO")
                    : S_ISSOCK(st.st_mode) ? std::string("a socket")
                    : S_ISCHR(st.st_mode)  ? std::string("a character device")
                                           : std::string("a special file")) +
                   "; expected a new path or a regular file to replace (ffr never writes onto "
                   "anything else)");
}

}  // namespace

void write_file_atomic(const std::string& path, const std::string& content) {
  namespace fs = std::filesystem;
  check_target(path);
  fs::path target(path);
  fs::path dir = target.parent_path().empty() ? fs::path(".") : target.parent_path();
  const InterruptDeferral hold;  // from the temporary file's creation to its rename or removal
  remove_stray_temporaries(dir, target.filename().string());
  const std::string pattern = (dir / ("." + target.filename().string() + ".tmp.XXXXXX")).string();
  std::string tmpl;
  int fd = -1;
  for (int attempt = 0; fd < 0; ++attempt) {
    tmpl = pattern;
    fd = ::mkstemp(tmpl.data());
    if (fd < 0) {
      throw InputError(path + ": cannot create a temporary file in " + dir.string() + ": " +
                       std::strerror(errno));
    }
    // Locked for its whole life, so that another writer's clean-up leaves it alone; if one
    // removed it between mkstemp and flock, make another.
    struct stat st;
    if (::flock(fd, LOCK_EX) != 0 || ::fstat(fd, &st) != 0 || st.st_nlink == 0) {
      ::close(fd);
      fd = -1;
      if (attempt >= 100) throw RuntimeError(path + ": cannot keep a temporary file in " + dir.string());
    }
  }
  std::size_t written = 0;
  while (written < content.size()) {
    ssize_t n = ::write(fd, content.data() + written, content.size() - written);
    if (n < 0) {
      if (errno == EINTR) continue;
      int err = errno;
      ::close(fd);
      ::unlink(tmpl.c_str());
      throw RuntimeError(path + ": write failed: " + std::strerror(err));
    }
    written += static_cast<std::size_t>(n);
  }
  if (::fsync(fd) != 0) {
    int err = errno;
    ::close(fd);
    ::unlink(tmpl.c_str());
    throw RuntimeError(path + ": write failed: " + std::strerror(err));
  }
  ::fchmod(fd, 0644);
  if (pending_interrupt() != 0 && !outputs_committed()) {
    // A signal came while this group was being written and nothing of it is in place yet:
    // discard, so that the interrupted command leaves every output as it was.
    ::close(fd);
    ::unlink(tmpl.c_str());
    return;
  }
  check_target(path);  // still a regular file or nothing (it may have changed meanwhile)
  if (std::rename(tmpl.c_str(), path.c_str()) != 0) {
    int err = errno;
    ::close(fd);
    ::unlink(tmpl.c_str());
    throw RuntimeError(path +
                       ": cannot rename the temporary file into place: " + std::strerror(err));
  }
  note_outputs_committed();
  ::close(fd);  // releases the lock, after the rename
  // The rename itself reaches the disk with the folder's entry: fsync the folder (best effort;
  // some file systems refuse fsync on a folder, and the file is complete either way).
  const int dfd = ::open(dir.c_str(), O_RDONLY | O_DIRECTORY);
  if (dfd >= 0) {
    ::fsync(dfd);
    ::close(dfd);
  }
}

void remove_file_if_exists(const std::string& path) {
  if (::unlink(path.c_str()) != 0 && errno != ENOENT) {
    throw RuntimeError(path + ": cannot remove the stale file: " + std::strerror(errno));
  }
}

void ensure_directory(const std::string& dir) {
  namespace fs = std::filesystem;
  std::error_code ec;
  if (fs::exists(dir, ec)) {
    if (!fs::is_directory(dir, ec)) throw InputError(dir + ": exists and is not a folder");
    return;
  }
  fs::create_directories(dir, ec);
  if (ec) throw InputError(dir + ": cannot create folder: " + ec.message());
}

}  // namespace ffr::io
