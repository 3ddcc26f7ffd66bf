#include "io/output_guard.hpp"

#include <dirent.h>
#include <fcntl.h>
#include <stdio.h>
#include <sys/file.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cstring>
#include <filesystem>

#include "io/errors.hpp"
#include "io/interrupt.hpp"

namespace ffr::io {
namespace {

namespace fs = std::filesystem;

const char* kind_of(mode_t m) {
  if (S_ISDIR(m)) return "a folder";
  if (S_ISCHR(m)) return "a character device";
  if (S_ISBLK(m)) return "a block device";
  if (S_ISFIFO(m)) return "a FIFO";
  if (S_ISSOCK(m)) return "a socket";
  if (S_ISLNK(m)) return "a symbolic link";
  if (S_ISREG(m)) return "a regular file";
  return "a special file";
}

std::string quoted(const std::string& s) { return "\"" + s + "\""; }

// Removes a folder and what it holds (a staging folder or a previous run: no subfolders are
// expected, but any are removed too). Best effort: returns false if anything stayed.
bool remove_tree(const std::string& path) {
  std::error_code ec;
  fs::remove_all(path, ec);
  return !ec;
}

bool starts_with(const std::string& s, const std::string& prefix) {
  return s.size() >= prefix.size() && s.compare(0, prefix.size(), prefix) == 0;
}

void fsync_path(const std::string& path, int flags) {
  const int fd = ::open(path.c_str(), flags | O_CLOEXEC);
  if (fd >= 0) {
    ::fsync(fd);  // best effort: some file systems refuse fsync on a folder
    ::close(fd);
  }
}

double seconds_since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

// Writes one file of a staging folder: plain, fsynced (the folder is renamed as a whole, so no
// temporary file is needed inside it). Adds the seconds spent writing and in fsync to `times`.
void write_plain(const std::string& path, const std::string& content,
                 RunFolder::CommitTimes& times) {
  auto t0 = std::chrono::steady_clock::now();
  const int fd = ::open(path.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, 0644);
  if (fd < 0) throw RuntimeError(path + ": cannot create: " + std::strerror(errno));
  std::size_t written = 0;
  while (written < content.size()) {
    const ssize_t n = ::write(fd, content.data() + written, content.size() - written);
    if (n < 0) {
      if (errno == EINTR) continue;
      const int err = errno;
      ::close(fd);
      throw RuntimeError(path + ": write failed: " + std::strerror(err));
    }
    written += static_cast<std::size_t>(n);
  }
  times.write_s += seconds_since(t0);
  t0 = std::chrono::steady_clock::now();
  if (::fsync(fd) != 0) {
    const int err = errno;
    ::close(fd);
    throw RuntimeError(path + ": write failed: " + std::strerror(err));
  }
  if (::close(fd) != 0) throw RuntimeError(path + ": write failed: " + std::strerror(errno));
  times.sync_s += seconds_since(t0);
}

}  // namespace

bool same_file(const std::string& a, const std::string& b) {
  struct stat sa, sb;
  if (a.empty() || b.empty() || ::stat(a.c_str(), &sa) != 0 || ::stat(b.c_str(), &sb) != 0)
    return false;
  return sa.st_dev == sb.st_dev && sa.st_ino == sb.st_ino;
}

void check_output_file(const std::string& option, const std::string& path,
                       const std::vector<std::string>& inputs) {
  if (path.empty())
    throw InputError(option + ": got an empty path; expected the name of a file to write");
  struct stat st;
  if (::lstat(path.c_str(), &st) == 0) {
    if (S_ISLNK(st.st_mode))
      throw InputError(option + " " + path +
                       ": is a symbolic link; expected a new path or a regular file (ffr writes "
                       "by renaming a complete file into place, which would replace the link, "
                       "not what it points to: name the target itself)");
    if (!S_ISREG(st.st_mode))
      throw InputError(option + " " + path + ": is " + kind_of(st.st_mode) +
                       "; expected a new path or a regular file to replace");
  }
  for (const auto& in : inputs) {
    if (same_file(path, in))
      throw InputError(option + " " + path + ": is the input " + in +
                       " (the same file); expected an output that is none of the inputs, which "
                       "ffr never overwrites");
  }
}

void check_output_folder(const std::string& option, const std::string& path) {
  if (path.empty())
    throw InputError(option + ": got an empty path; expected the name of a folder to write into");
  struct stat st;
  if (::lstat(path.c_str(), &st) == 0 && !S_ISDIR(st.st_mode))
    throw InputError(option + " " + path + ": is " + kind_of(st.st_mode) +
                     "; expected a new path or a folder");
}

RunFolder::RunFolder(const std::string& option, std::string dir,
                     std::vector<std::string> file_names)
    : dir_(std::move(dir)), names_(std::move(file_names)) {
  if (dir_.empty())
    throw InputError(option + ": got an empty path; expected the name of a run folder");
  // The folder's own name and its parent, from the absolute, normalised path ("-o ." and
  // "-o runs/s4/" name real folders too).
  std::string abs = fs::absolute(dir_).lexically_normal().string();
  while (abs.size() > 1 && abs.back() == '/') abs.pop_back();
  const fs::path p(abs);
  name_ = p.filename().string();
  parent_ = p.parent_path().string();
  if (name_.empty() || name_ == "." || name_ == ".." || parent_.empty())
    throw InputError(option + " " + dir_ + ": names no folder ffr can replace; expected a folder "
                     "below an existing one (for example runs/s4)");

  struct stat st;
  if (::lstat(abs.c_str(), &st) == 0) {
    if (S_ISLNK(st.st_mode))
      throw InputError(option + " " + dir_ +
                       ": is a symbolic link; expected a new path or a run folder (a run "
                       "replaces the whole folder, which would replace the link: name the "
                       "folder itself)");
    if (!S_ISDIR(st.st_mode))
      throw InputError(option + " " + dir_ + ": is " + kind_of(st.st_mode) +
                       "; expected a new path or a run folder");
    // A run replaces the whole folder: refuse one that holds anything but a run's own files
    // (and the temporary files an older ffr left), so that nothing of the user's is lost.
    std::error_code ec;
    for (const auto& e : fs::directory_iterator(abs, ec)) {
      const std::string n = e.path().filename().string();
      bool ours = std::find(names_.begin(), names_.end(), n) != names_.end();
      for (const auto& f : names_) ours = ours || starts_with(n, "." + f + ".tmp.");
      if (!ours)
        throw InputError(option + " " + dir_ + ": holds " + quoted(n) +
                         ", which is not a file of a run; expected a new, empty or run folder "
                         "(a run replaces the whole folder: choose another folder or move " +
                         n + " away)");
    }
    if (ec) throw InputError(option + " " + dir_ + ": cannot list the folder: " + ec.message());
  }

  std::error_code ec;
  fs::create_directories(parent_, ec);
  if (ec) throw InputError(option + " " + dir_ + ": cannot create the folder " + parent_ + ": " +
                           ec.message());
  // The lock: a file beside the folder, held with flock for the whole run. A lock file whose
  // owner died is taken over (flock locks die with their process); after taking it, the path is
  // checked to still name the file locked, since the previous owner removes it when it is done.
  const std::string lock_path = parent_ + "/." + name_ + ".lock";
  for (int attempt = 0; attempt < 100; ++attempt) {
    const int fd = ::open(lock_path.c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0644);
    if (fd < 0)
      throw InputError(option + " " + dir_ + ": cannot create the lock file " + lock_path + ": " +
                       std::strerror(errno));
    if (::flock(fd, LOCK_EX | LOCK_NB) != 0) {
      const int err = errno;
      ::close(fd);
      if (err == EWOULDBLOCK)
        throw InputError(option + " " + dir_ +
                         ": another ffr run is writing this folder (its lock " + lock_path +
                         " is held); expected one run per folder at a time: wait for it to "
                         "finish or choose another folder");
      throw InputError(option + " " + dir_ + ": cannot lock " + lock_path + ": " +
                       std::strerror(err));
    }
    struct stat by_fd, by_path;
    if (::fstat(fd, &by_fd) == 0 && ::stat(lock_path.c_str(), &by_path) == 0 &&
        by_fd.st_dev == by_path.st_dev && by_fd.st_ino == by_path.st_ino) {
      lock_fd_ = fd;
      set_interrupt_cleanup(lock_path.c_str());  // an interrupt that ends the run removes it
      break;
    }
    ::close(fd);  // removed by its previous owner between our open and flock: take the new one
  }
  if (lock_fd_ < 0)
    throw InputError(option + " " + dir_ + ": cannot take the lock " + lock_path +
                     " (it kept being replaced)");

  // What killed runs of this folder left: staging folders and previous runs set aside. Holding
  // the lock, no other run of this folder is active, so each is a leftover.
  const std::string staging = "." + name_ + ".run.", old = "." + name_ + ".old.";
  for (const auto& e : fs::directory_iterator(parent_, ec)) {
    const std::string n = e.path().filename().string();
    if (starts_with(n, staging) || starts_with(n, old)) remove_tree(e.path().string());
  }
}

void RunFolder::check_inputs(const std::vector<std::string>& inputs) const {
  const std::string target = parent_ + "/" + name_;
  for (const auto& in : inputs) {
    if (in.empty()) continue;
    const fs::path p = fs::path(in).parent_path();
    if (same_file(p.empty() ? "." : p.string(), target))
      throw InputError("-o " + dir_ + ": holds the input " + in +
                       "; expected a run folder that holds none of the run's inputs (a run "
                       "replaces the whole folder)");
  }
}

RunFolder::~RunFolder() {
  if (lock_fd_ >= 0) {
    set_interrupt_cleanup(nullptr);
    // Remove the lock file while holding it (the next run re-checks the path after locking).
    ::unlink((parent_ + "/." + name_ + ".lock").c_str());
    ::close(lock_fd_);
  }
}

void RunFolder::commit(const std::vector<std::pair<std::string, std::string>>& files,
                       CommitTimes* times) {
  CommitTimes local;
  CommitTimes& tm = times ? *times : local;
  const auto t_start = std::chrono::steady_clock::now();
  // Whatever is not writing the files' bytes (creating the staging folder, the fsyncs, the
  // renames and removing the previous run) counts as syncing, set at every exit.
  struct SyncClock {
    CommitTimes& tm;
    std::chrono::steady_clock::time_point t0;
    ~SyncClock() { tm.sync_s = seconds_since(t0) - tm.write_s; }
  } sync_clock{tm, t_start};
  const std::string target = parent_ + "/" + name_;
  const InterruptDeferral hold;  // from the staging folder's creation to the end
  std::string staging = parent_ + "/." + name_ + ".run.XXXXXX";
  if (::mkdtemp(staging.data()) == nullptr)
    throw RuntimeError(dir_ + ": cannot create the staging folder " + staging + ": " +
                       std::strerror(errno));
  ::chmod(staging.c_str(), 0755);
  try {
    for (const auto& [name, content] : files) write_plain(staging + "/" + name, content, tm);
  } catch (...) {
    remove_tree(staging);
    throw;
  }
  fsync_path(staging, O_RDONLY | O_DIRECTORY);
  if (pending_interrupt() != 0 && !outputs_committed()) {
    remove_tree(staging);  // interrupted while writing: the folder stays as it was
    return;
  }
  struct stat st;
  const bool exists = ::lstat(target.c_str(), &st) == 0;
  bool swapped = false;
  if (exists) {
    // One step: exchange the two folders (Linux renameat2); the previous run is then at the
    // staging name and is removed.
    if (::renameat2(AT_FDCWD, staging.c_str(), AT_FDCWD, target.c_str(), RENAME_EXCHANGE) == 0) {
      swapped = true;
    } else if (errno == EINVAL || errno == ENOSYS || errno == ENOTSUP) {
      // A file system without the exchange: set the previous run aside, then rename the new one
      // into place (between the two renames the folder is missing, never mixed).
      std::string aside = parent_ + "/." + name_ + ".old.XXXXXX";
      if (::mkdtemp(aside.data()) == nullptr || ::rmdir(aside.c_str()) != 0 ||
          std::rename(target.c_str(), aside.c_str()) != 0) {
        const int err = errno;
        remove_tree(staging);
        throw RuntimeError(dir_ + ": cannot set the previous run aside: " + std::strerror(err));
      }
      note_outputs_committed();
      if (std::rename(staging.c_str(), target.c_str()) != 0) {
        const int err = errno;
        std::rename(aside.c_str(), target.c_str());  // put the previous run back
        remove_tree(staging);
        throw RuntimeError(dir_ + ": cannot rename the new run into place: " +
                           std::strerror(err));
      }
      remove_tree(aside);
      fsync_path(parent_, O_RDONLY | O_DIRECTORY);
      return;
    } else {
      const int err = errno;
      remove_tree(staging);
      throw RuntimeError(dir_ + ": cannot put the new run in place: " + std::strerror(err));
    }
  } else if (std::rename(staging.c_str(), target.c_str()) != 0) {
    const int err = errno;
    remove_tree(staging);
    throw RuntimeError(dir_ + ": cannot rename the new run into place: " + std::strerror(err));
  }
  note_outputs_committed();
  if (swapped) remove_tree(staging);  // the previous run
  fsync_path(parent_, O_RDONLY | O_DIRECTORY);
}

}  // namespace ffr::io
