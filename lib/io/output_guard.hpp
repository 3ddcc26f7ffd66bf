#pragma once
/// @file output_guard.hpp
/// What ffr refuses to write onto, and how a run folder is replaced in one step
/// (docs/hardening.md, section 5).
///
/// - An output file must be a new path or an existing regular file that is none of the command's
///   inputs (compared by device and inode, so another spelling, a hard link or a symbolic link to
///   an input is caught). An empty path, a folder, a device, a FIFO, a socket and a symbolic link
///   are refused before any work starts.
/// - A run folder (`simulate -o DIR`) is written into a fresh sibling `.DIR.run.XXXXXX` and put
///   in place of DIR with one rename (an exchange when DIR exists), so DIR always holds exactly
///   one complete run: the previous one until the new one is complete. A lock (`.DIR.lock`
///   beside DIR, flock) makes a second run into the same folder fail at once with a message; the
///   run that holds it removes what killed runs left (`.DIR.run.*`, `.DIR.old.*`).
#include <string>
#include <utility>
#include <vector>

namespace ffr::io {

/// Refuses `path` as the output named by `option` ("-o"): empty, an existing non-regular file or
/// symbolic link, or the same file as one of `inputs` (missing inputs are ignored). Throws
/// InputError naming the option, the path and the reason.
void check_output_file(const std::string& option, const std::string& path,
                       const std::vector<std::string>& inputs);

/// The same for an output folder that holds files of its own (`--responses-dir`): empty, or an
/// existing path that is not a folder.
void check_output_folder(const std::string& option, const std::string& path);

/// True if both paths name existing files with the same device and inode.
bool same_file(const std::string& a, const std::string& b);

/// A run folder replaced in one step; see the file comment. Construct it before the work: the
/// constructor checks the target, takes the lock and cleans what killed runs left; commit()
/// writes and replaces. A RunFolder that is destroyed without a commit leaves DIR as it was.
class RunFolder {
 public:
  /// `dir` is the folder; `file_names` the names a run may hold (a folder that holds anything
  /// else is refused: a run replaces the whole folder). Throws InputError for an empty path, an
  /// existing non-folder or a symbolic link, a folder with other files, or a folder another run
  /// is writing (the lock is held).
  RunFolder(const std::string& option, std::string dir, std::vector<std::string> file_names);
  ~RunFolder();
  RunFolder(const RunFolder&) = delete;
  RunFolder& operator=(const RunFolder&) = delete;

  /// Refuses (InputError) if one of `inputs` lies in the folder: replacing it would remove it.
  void check_inputs(const std::vector<std::string>& inputs) const;

  /// Writes `files` (name, content; names from the constructor's list) into a fresh sibling,
  /// fsyncs them and the sibling, and puts it in place of the folder in one rename; the previous
  /// run is then removed. SIGINT/SIGTERM are held from the sibling's creation to the end; a
  /// signal that arrives before the rename discards the sibling (the folder stays as it was).
  /// Throws RuntimeError (the folder is left as it was) if any step fails. `times`, if given,
  /// receives the seconds spent writing the files and in fsync (files, folders) and renames.
  struct CommitTimes {
    double write_s = 0.0, sync_s = 0.0;
  };
  void commit(const std::vector<std::pair<std::string, std::string>>& files,
              CommitTimes* times = nullptr);

  const std::string& dir() const { return dir_; }

 private:
  std::string dir_, parent_, name_;
  std::vector<std::string> names_;
  int lock_fd_ = -1;
};

}  // namespace ffr::io
